#!/usr/bin/env python3
"""compare_message.py GOT WANT: exit 0 if the error message GOT matches the golden message WANT.

The text between numbers must be identical; the numbers are compared as numbers, never as
text, because a message may quote a computed value (a matrix entry, a residual) whose last
digits depend on the processor, the BLAS kernel and the compiler. Tolerance: |got - want| <=
REL_TOL * max(|got|, |want|) + ABS_TOL, with REL_TOL = 1e-9 (a computed entry differs between
kernels by a few ulps, ~1e-15 relative; 1e-9 still tells any real change of a value apart) and
ABS_TOL = 1e-300 (so that 0 matches only 0 or a denormal). Integers (line and column numbers,
indices, counts) fall under the same rule and so must be equal.
"""
import re
import sys

REL_TOL = 1e-9
ABS_TOL = 1e-300
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def split(message):
    """The text pieces and the numbers of `message`, in order."""
    texts, numbers, pos = [], [], 0
    for m in NUMBER.finditer(message):
        texts.append(message[pos:m.start()])
        numbers.append(m.group(0))
        pos = m.end()
    texts.append(message[pos:])
    return texts, numbers


def explain(got, want):
    gt, gn = split(got)
    wt, wn = split(want)
    if len(gn) != len(wn):
        return f"{len(gn)} numbers in the message, {len(wn)} in the golden one"
    for i, (a, b) in enumerate(zip(gt, wt)):
        if a != b:
            return f"text piece {i} differs: {a!r} vs {b!r}"
    for a, b in zip(gn, wn):
        x, y = float(a), float(b)
        if abs(x - y) > REL_TOL * max(abs(x), abs(y)) + ABS_TOL:
            return f"number {a} differs from {b} by more than {REL_TOL:g} relative"
    return None


def main():
    if len(sys.argv) != 3:
        print("usage: compare_message.py GOT WANT", file=sys.stderr)
        return 2
    why = explain(sys.argv[1], sys.argv[2])
    if why:
        print(why)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
