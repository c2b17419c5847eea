"""One module per report section; each ``build(results, checks)`` returns a ``Section``
and appends its verification checks to ``checks`` (shown in the summary).

The body sections are registered here in report order; their numbers follow from it (the
summary is section 1, provenance the last). A section module may also define
``jobs(profile) -> list[Job]``: the result files it needs, added to every report profile
(``report.profiles``). Adding a section is one module and one line in ``_BUILTIN``.
"""

from __future__ import annotations

import importlib

from ...registry import Registry

SECTIONS: Registry = Registry("section")

# id -> module in this package with build(results, checks) -> Section [and jobs(profile)]
_BUILTIN = {
    "operators": "operators",
    "paper": "paper",
    "grid": "grid_reference",
    "speed": "speed",
    "stability": "stability",
    "scenes": "scenes",
    "disorder": "disorder",
    "external": "external",  # only with `report --external FILE...` (its ``wanted``)
}

for _id, _module in _BUILTIN.items():
    SECTIONS.register(_id, f"{__name__}.{_module}")


def section_module(section_id: str):
    """The module of a registered section (imported on first use)."""
    return importlib.import_module(SECTIONS.get(section_id))


def section_jobs(profile: str, sections=None) -> list:
    """Every job the registered sections (or only ``sections``, ids) ask for in ``profile``."""
    out = []
    for sid in SECTIONS if sections is None else sections:
        mod = section_module(sid)
        if hasattr(mod, "jobs"):
            out.extend(mod.jobs(profile))
    return out


def check_sections(sections) -> list[str]:
    """``sections`` (ids) validated against the registry, in report order (InputError)."""
    from ...errors import InputError, quote

    wanted = list(dict.fromkeys(sections))
    unknown = [s for s in wanted if s not in SECTIONS]
    if unknown or not wanted:
        raise InputError(
            f"--sections: unknown section {quote(unknown[0]) if unknown else '(none given)'}; "
            f"valid: {', '.join(SECTIONS)} (comma-separated)"
        )
    return [s for s in SECTIONS if s in wanted]


def section_reads(sections) -> set[str]:
    """The profile jobs' producers that ``sections`` read (their modules' ``READS``)."""
    return {prod for sid in sections for prod in getattr(section_module(sid), "READS", ())}
