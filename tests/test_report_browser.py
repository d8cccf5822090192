"""The campaign report opens in a real browser: headless Chromium (Debian's package; .ci/run installs
it) renders report.html, and a small script run after the page's load event lists every <img>
that did not decode (complete and naturalWidth > 0), every <section> present, every element that
reaches past the page's right edge outside a scrolling box, and every table without a header row
matching its columns. The same checks on copies with one corrupted figure, a too wide element
and a table without a header must see them (the checks can fail)."""
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from edt_exudyn.apps.report import expected_sections

from test_campaign import quick_campaign

CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if Path(p).exists()), None
                ) or shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (Debian: apt-get install -y "
                                                          "chromium; .ci/run does it)")

PROBE = """<script>window.addEventListener('load', function () {
  var imgs = [].slice.call(document.images);
  var page = document.documentElement, right = document.body.getBoundingClientRect().right;
  function scrolls(el) {   // inside a box that scrolls or clips its content: that box holds it
    for (var p = el.parentElement; p && p !== document.body; p = p.parentElement) {
      var o = getComputedStyle(p).overflowX;
      if (o === 'auto' || o === 'scroll' || o === 'hidden') { return true; }
    }
    return false;
  }
  var overflowing = [].slice.call(document.body.querySelectorAll('*')).filter(function (el) {
    return el.getClientRects().length && el.getBoundingClientRect().right > right + 1 && !scrolls(el);
  }).map(function (el) { return el.tagName + ': ' + (el.textContent || el.alt || '').slice(0, 60); });
  var headless = [].slice.call(document.querySelectorAll('table')).filter(function (t) {
    var head = t.querySelectorAll('thead th').length, row = t.querySelector('tbody tr');
    return head === 0 || (row && row.children.length !== head);
  }).map(function (t) { return t.textContent.slice(0, 60); });
  var result = {images: imgs.length,
                broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                            .map(function (i) { return i.alt; }),
                page_scrolls_sideways: page.scrollWidth > page.clientWidth,
                overflowing: overflowing, tables: document.querySelectorAll('table').length, headless: headless,
                sections: [].slice.call(document.querySelectorAll('section')).map(function (s) { return s.id; })};
  var pre = document.createElement('pre');
  pre.id = 'browser-check';
  pre.textContent = JSON.stringify(result);
  document.body.appendChild(pre);
});</script>"""


def render(page: Path, profile: Path) -> dict:
    """What the probe saw in ``page`` (a copy of the report with the probe appended)."""
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", "--virtual-time-budget=15000", "--window-size=1280,900", "--dump-dom",
           page.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=180).stdout
    m = re.search(r'<pre id="browser-check">(.*?)</pre>', dom, re.S)
    assert m, f"the probe did not run; Chromium printed {dom[:300]!r}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def test_report_renders_with_every_figure_and_section(tmp_path_factory, tmp_path):
    report = quick_campaign(tmp_path_factory) / "report.html"
    html = report.read_text()
    n_img = html.count("<img ")
    page = tmp_path / "report.html"
    page.write_text(html.replace("</body>", PROBE + "</body>"))
    seen = render(page, tmp_path / "profile")
    assert seen["images"] == n_img >= 10
    assert seen["broken"] == []
    assert seen["sections"] == expected_sections()
    # the layout facts (issue 24 item 6): nothing wider than the page, every table with a header
    assert not seen["page_scrolls_sideways"] and seen["overflowing"] == []
    assert seen["tables"] == html.count("<table>") >= 10 and seen["headless"] == []
    # the check can fail: a wide element and a table without a header are seen
    planted = "<div style='width:4000px'>too wide</div><table><tbody><tr><td>x</td></tr></tbody></table>"
    page.write_text(html.replace("</body>", planted + PROBE + "</body>"))
    seen = render(page, tmp_path / "profile")
    assert seen["page_scrolls_sideways"] and any("too wide" in e for e in seen["overflowing"])
    assert len(seen["headless"]) == 1
    # a corrupted figure is seen as broken
    first = re.search(r'src="data:image/png;base64,([A-Za-z0-9+/=]{40})', html).group(1)
    page.write_text(html.replace(first, "A" * 40, 1).replace("</body>", PROBE + "</body>"))
    seen = render(page, tmp_path / "profile")
    assert len(seen["broken"]) == 1
