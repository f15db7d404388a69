"""Findings and the report: readable text, JSON, and JUnit XML for CI systems.

A finding names the file (relative to the checked folder), the element (a JSON
pointer into a glTF document, a USD prim path, or a manifest entry) and what
was expected. Every check that ran is recorded, so a JUnit report lists the
passing checks as test cases too.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from xml.etree import ElementTree as ET

# How many findings of one check (one kind) the text, JSON and JUnit reports show;
# the rest are counted ("... and K more"), so 100,000 bad elements print a screenful
# and every count stays exact.
SHOWN_PER_CHECK = 20
SHOWN_IN_JSON = 100


def capped(findings: Iterable[Finding], limit: int) -> tuple[list[Finding], dict[str, int]]:
    """The first ``limit`` findings of each check, in order, and how many of each
    check were left out (only checks with some left out)."""
    shown: list[Finding] = []
    seen: dict[str, int] = {}
    for f in findings:
        seen[f.check] = seen.get(f.check, 0) + 1
        if seen[f.check] <= limit:
            shown.append(f)
    return shown, {c: n - limit for c, n in seen.items() if n > limit}


@dataclass(frozen=True)
class Finding:
    """One problem: check id (for example ``gltf.bounds``), file, element, message."""

    check: str
    file: str
    element: str
    message: str

    def line(self) -> str:
        where = f"{self.file}: {self.element}" if self.element else self.file
        return f"{where}: {self.message} [{self.check}]"


@dataclass(frozen=True)
class CheckRun:
    """A check that ran on one file, and what it found (empty: it passed)."""

    check: str
    file: str
    findings: tuple[Finding, ...] = ()
    seconds: float = 0.0


@dataclass
class Report:
    """Everything ``check_folder`` found in ``folder``."""

    folder: str
    runs: list[CheckRun] = field(default_factory=list)

    @property
    def findings(self) -> list[Finding]:
        return [f for run in self.runs for f in run.findings]

    @property
    def ok(self) -> bool:
        return not self.findings

    def files(self) -> list[str]:
        return sorted({r.file for r in self.runs})

    def summary(self) -> str:
        n, runs, files = len(self.findings), len(self.runs), len(self.files())
        verdict = "ok" if not n else f"{n} problem{'s' if n != 1 else ''}"
        return f"{self.folder}: {verdict} ({runs} checks on {files} files)"

    def failure_lines(self, limit: int = SHOWN_PER_CHECK) -> list[str]:
        """One ``FAIL`` line per finding, at most ``limit`` per check (grouped by check,
        in the order checks first found something), each group's rest counted."""
        shown, omitted = capped(self.findings, limit)
        lines: list[str] = []
        for check in dict.fromkeys(f.check for f in shown):
            lines += [f"FAIL {f.line()}" for f in shown if f.check == check]
            if check in omitted:
                lines.append(f"FAIL ... and {omitted[check]} more [{check}]")
        return lines

    def to_text(self, limit: int = SHOWN_PER_CHECK) -> str:
        return "\n".join([*self.failure_lines(limit), self.summary()]) + "\n"

    def to_json(self, limit: int = SHOWN_IN_JSON) -> dict:
        """The report as JSON data: ``problems`` the exact count, ``findings`` at most
        ``limit`` per check, ``omitted`` how many of each check were left out."""
        shown, omitted = capped(self.findings, limit)
        return {
            "folder": self.folder,
            "ok": self.ok,
            "checks": len(self.runs),
            "files": self.files(),
            "problems": len(self.findings),
            "findings": [asdict(f) for f in shown],
            "omitted": omitted,
            "runs": [
                {
                    "check": r.check,
                    "file": r.file,
                    "ok": not r.findings,
                    "problems": len(r.findings),
                }
                for r in self.runs
            ],
        }

    def to_junit(self) -> bytes:
        """JUnit XML: one test suite per file, one test case per check on it."""
        root = ET.Element(
            "testsuites",
            name="planetbake check",
            tests=str(len(self.runs)),
            failures=str(sum(1 for r in self.runs if r.findings)),
        )
        for file in self.files():
            runs = [r for r in self.runs if r.file == file]
            suite = ET.SubElement(
                root,
                "testsuite",
                name=file,
                tests=str(len(runs)),
                failures=str(sum(1 for r in runs if r.findings)),
                errors="0",
                time=f"{sum(r.seconds for r in runs):.3f}",
            )
            for r in runs:
                case = ET.SubElement(
                    suite,
                    "testcase",
                    classname=_classname(file),
                    name=r.check,
                    time=f"{r.seconds:.3f}",
                )
                if r.findings:
                    failure = ET.SubElement(
                        case,
                        "failure",
                        type=r.check,
                        message=f"{len(r.findings)} problem(s): {r.findings[0].line()}"[:500],
                    )
                    shown = [f.line() for f in r.findings[:SHOWN_IN_JSON]]
                    if len(r.findings) > SHOWN_IN_JSON:
                        shown.append(f"... and {len(r.findings) - SHOWN_IN_JSON} more")
                    failure.text = "\n".join(shown)
        ET.indent(root)
        return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def _classname(file: str) -> str:
    """A JUnit class name for a file: folders become packages, dots underscores
    (``assets/planet_ocean.usdc`` -> ``assets.planet_ocean_usdc``)."""
    return file.replace(".", "_").replace("/", ".")


def to_json_text(report: Report) -> str:
    return json.dumps(report.to_json(), indent=2)
