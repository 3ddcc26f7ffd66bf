#!/usr/bin/env python3
"""check_registered.py TESTS_DIR BUILD_DIR: every Catch2 TEST_CASE in TESTS_DIR/**/*.cpp is one
CTest test of BUILD_DIR (`ctest -N`), by its exact name.

A name that catch_discover_tests splits (a ';' in it) or does not register would otherwise never
run and never fail; each test also runs with `--warn NoTests`, so a name that matches no case
fails instead of passing with "No tests ran".
"""
import pathlib
import re
import subprocess
import sys

CASE = re.compile(r'\bTEST_CASE\s*\(\s*"((?:[^"\\]|\\.)*)"')


def source_cases(tests_dir):
    cases = {}
    for path in sorted(pathlib.Path(tests_dir).rglob("*.cpp")):
        for m in CASE.finditer(path.read_text(encoding="utf-8")):
            name = bytes(m.group(1), "utf-8").decode("unicode_escape").encode("latin-1").decode("utf-8")
            cases.setdefault(name, []).append(str(path))
    return cases


def ctest_names(build_dir):
    out = subprocess.run(["ctest", "--test-dir", build_dir, "-N"], capture_output=True, text=True,
                         check=True).stdout
    return {m.group(1) for m in re.finditer(r"^\s*Test\s+#\d+: (.*)$", out, re.M)}


def main():
    if len(sys.argv) != 3:
        print("usage: check_registered.py TESTS_DIR BUILD_DIR", file=sys.stderr)
        return 2
    cases = source_cases(sys.argv[1])
    names = ctest_names(sys.argv[2])
    bad = 0
    for name, files in sorted(cases.items()):
        if len(files) > 1:
            print(f"TEST_CASE {name!r} is defined {len(files)} times: {', '.join(files)}")
            bad += 1
        if ";" in name:
            print(f"TEST_CASE {name!r} ({files[0]}) contains ';', which catch_discover_tests splits")
            bad += 1
        elif name not in names:
            print(f"TEST_CASE {name!r} ({files[0]}) is not a CTest test")
            bad += 1
    print(f"{len(cases)} TEST_CASEs in the sources, {len(names)} CTest tests; {bad} problems")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
