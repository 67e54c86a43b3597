#!/usr/bin/env python3
"""Run the IOOS compliance-checker (CF-1.8 and ACDD-1.3) on NetCDF files and
fail on any high-priority failure.

Usage: compliance.py FILE.nc [FILE.nc ...]   (compliance-checker on PATH)

Every high-priority check whose score is below its possible score is
printed with its messages; the exit status is 1 when there is any.
"""
import json
import subprocess
import sys
import tempfile


def failures(path):
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        # compliance-checker's own exit status says whether the file scored
        # full marks at every level; we judge the high priorities alone.
        subprocess.run(
            ["compliance-checker", "--test", "cf:1.8", "--test", "acdd:1.3",
             "--format", "json", "--output", out.name, path],
            check=False, stdout=subprocess.DEVNULL,
        )
        report = json.load(open(out.name))
    found = []
    for test, result in report.items():
        if not isinstance(result, dict):
            continue
        for check in result.get("high_priorities", []):
            scored, possible = check.get("value", [0, 0])
            if scored < possible:
                found.append(f"{path}: {test}: {check['name']}: {'; '.join(check.get('msgs', []))}")
    if not any(isinstance(r, dict) and "high_priorities" in r for r in report.values()):
        found.append(f"{path}: the checker produced no result")
    return found


def main(paths):
    bad = [line for p in paths for line in failures(p)]
    for line in bad:
        print(line)
    print(f"{len(paths)} files checked, {len(bad)} high-priority failures")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
