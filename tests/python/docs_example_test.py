#!/usr/bin/env python3
"""docs_example_test.py SOURCE_DIR WORK: docs/python.md's example (the first ```python block of
its section "Example: scenario 4, designed and plotted") run as written, in an empty folder WORK
that holds only a link to configs/, with PYTHONPATH=build/python and MPLBACKEND=Agg (set by
CTest). It must exit 0, print each region's nadir and write s4.png (a PNG); its run's metrics
must reproduce the recorded answer tests/data/answers/s4-central.metrics.json within
tests/data/answers/tolerances.json (tests/cli/compare_json.py), as the README's pipeline does.
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys


def main():
    src, work = pathlib.Path(sys.argv[1]).resolve(), pathlib.Path(sys.argv[2]).resolve()
    lines = (src / "docs/python.md").read_text().split("\n")
    start = lines.index("## Example: scenario 4, designed and plotted")
    i = next(k for k in range(start, len(lines)) if lines[k].startswith("```python"))
    j = next(k for k in range(i + 1, len(lines)) if lines[k].startswith("```"))
    code = "\n".join(lines[i + 1:j]) + "\n"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    (work / "configs").symlink_to(src / "configs")
    # The example's run, kept for the comparison: the block as written, then its metrics saved.
    (work / "example.py").write_text(code)
    (work / "check.py").write_text(
        code + "\nimport json\nopen('s4.metrics.json', 'w').write(json.dumps(run['metrics']))\n")
    p = subprocess.run([sys.executable, "check.py"], cwd=work, capture_output=True, text=True)
    print(p.stdout, p.stderr, sep="")
    fails = []
    if p.returncode != 0:
        fails.append(f"the example exited {p.returncode}")
    png = work / "s4.png"
    if not png.is_file() or png.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
        fails.append("the example wrote no s4.png")
    for region in ("Central", "Eastern", "Southern", "Western"):
        if not any(l.startswith(region) and "nadir" in l for l in p.stdout.split("\n")):
            fails.append(f"no nadir line for {region}")
    if (work / "s4.metrics.json").is_file():
        c = subprocess.run([sys.executable, str(src / "tests/cli/compare_json.py"), str(work / "s4.metrics.json"),
                            str(src / "tests/data/answers/s4-central.metrics.json"),
                            "--table", str(src / "tests/data/answers/tolerances.json"),
                            "--ignore", "/scenario/hash_sha256"], capture_output=True, text=True)
        if c.returncode != 0:
            fails.append("the example's s4 run does not reproduce the recorded answer:\n" + c.stdout + c.stderr)
    else:
        fails.append("no metrics from the example's run")
    for f in fails:
        print("FAIL:", f)
    if not fails:
        print("PASS: docs/python.md's example ran as written; s4 reproduces its answer; s4.png written")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
