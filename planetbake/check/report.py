"""Findings and the report: readable text, JSON, and JUnit XML for CI systems.

A finding names the file (relative to the checked folder), the element (a JSON
pointer into a glTF document, a USD prim path, or a manifest entry) and what
was expected. Every check that ran is recorded, so a JUnit report lists the
passing checks as test cases too.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from xml.etree import ElementTree as ET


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

    def to_text(self) -> str:
        lines = [f"FAIL {f.line()}" for f in self.findings]
        return "\n".join([*lines, self.summary()]) + "\n"

    def to_json(self) -> dict:
        return {
            "folder": self.folder,
            "ok": self.ok,
            "checks": len(self.runs),
            "files": self.files(),
            "findings": [asdict(f) for f in self.findings],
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
                    failure.text = "\n".join(f.line() for f in r.findings)
        ET.indent(root)
        return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def _classname(file: str) -> str:
    """A JUnit class name for a file: folders become packages, dots underscores
    (``assets/planet_ocean.usdc`` -> ``assets.planet_ocean_usdc``)."""
    return file.replace(".", "_").replace("/", ".")


def to_json_text(report: Report) -> str:
    return json.dumps(report.to_json(), indent=2)
