"""The campaign report opens in a real browser: headless Chromium (Debian's package; .ci/run installs
it) renders report.html, and a small script run after the page's load event lists every <img>
that did not decode (complete and naturalWidth > 0) and every <section> present. The same check
on a copy with one corrupted figure must see it broken (the check can fail)."""
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from edt_exudyn.report import expected_sections

from test_campaign import quick_campaign

CHROMIUM = next((p for p in ("/usr/bin/chromium", "/usr/bin/chromium-browser") if Path(p).exists()), None
                ) or shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (Debian: apt-get install -y "
                                                          "chromium; .ci/run does it)")

PROBE = """<script>window.addEventListener('load', function () {
  var imgs = [].slice.call(document.images);
  var result = {images: imgs.length,
                broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                            .map(function (i) { return i.alt; }),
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
           f"--user-data-dir={profile}", "--virtual-time-budget=15000", "--dump-dom", page.as_uri()]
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
    # a corrupted figure is seen as broken
    first = re.search(r'src="data:image/png;base64,([A-Za-z0-9+/=]{40})', html).group(1)
    page.write_text(html.replace(first, "A" * 40, 1).replace("</body>", PROBE + "</body>"))
    seen = render(page, tmp_path / "profile")
    assert len(seen["broken"]) == 1
