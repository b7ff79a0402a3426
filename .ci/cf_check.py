"""Offline CF-1.11 compliance check (IOOS compliance-checker) of every netCDF file the CI
workflow wrote under results/.  Exit 1 when any file fails a high- or medium-priority check."""

import sys
from pathlib import Path

from compliance_checker.runner import CheckSuite, ComplianceChecker


def main(root: str = "results") -> int:
    CheckSuite.load_all_available_checkers()
    files = sorted(p for p in Path(root).rglob("*.nc") if not p.name.startswith("."))
    if not files:
        print(f"cf_check: no netCDF files under {root}", file=sys.stderr)
        return 1
    failed = []
    for f in files:
        report = f.with_suffix(".cf.txt")
        ok, errors = ComplianceChecker.run_checker(str(f), ["cf:1.11"], 0, "normal",
                                                   output_filename=str(report), output_format="text")
        print(f"cf_check: {f}: {'ok' if ok and not errors else 'FAILED'}")
        if not ok or errors:
            failed.append(f)
            print(report.read_text()[:4000])
    print(f"cf_check: {len(files) - len(failed)} of {len(files)} files pass CF-1.11 (compliance-checker)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
