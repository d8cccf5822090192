"""The versioned schema of summary.json, sweep.json and campaign.json (docs/output-schema.md).

Version 2 (this one) gives every field one meaning: ``status`` is a word (status.STATUS_WORDS:
ok / stopped / interrupted / failed), the numeric code of physics/kernels/status.py is ``status_code``,
and ``schema_version`` says which version wrote the file. Version 1 (no ``schema_version``)
had the numeric code under ``status``; :func:`upgrade_summary` reads it as version 2, so old run
directories still read (``edt.read_run``), plot and report.
"""
from __future__ import annotations

from edt_exudyn.engine.status import status_word

SCHEMA_VERSION = 2
FIRST_VERSION = 1       # files written before ``schema_version`` existed


def status_fields(code: int) -> dict:
    """``status`` (the word), ``status_code`` and ``schema_version`` of a run that ended on ``code``."""
    return {"schema_version": SCHEMA_VERSION, "status": status_word(code), "status_code": int(code)}


def upgrade_summary(summary: dict) -> dict:
    """A summary.json of any version as version 2 (a new dict; the file is left as it is): a
    version-1 numeric ``status`` becomes ``status_code`` with its word under ``status``."""
    out = dict(summary)
    version = out.get("schema_version", FIRST_VERSION)
    status = out.get("status")
    if version < 2 and isinstance(status, int) and not isinstance(status, bool):
        out.update(status_fields(status))
    out["schema_version"] = max(int(version), SCHEMA_VERSION)
    return out
