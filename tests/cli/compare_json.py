#!/usr/bin/python3
"""compare_json.py ACTUAL EXPECTED [--table FILE] [--tol PATTERN=ABS,REL]... [--ignore PATTERN]...

Compares two JSON documents: the structure (object keys, array lengths, types) and every string,
boolean and null exactly; every number with |a - b| <= abs + rel * |b| (b the expected value).
Exit 0 if they agree, 1 with one line per difference (its JSON pointer, both values, the
tolerance that applied) if not, 2 on a usage error or a file that is not JSON.

Tolerances and ignored fields come from a table: an object
    {"default": {"abs": A, "rel": R},
     "tolerances": [{"pattern": P, "abs": A, "rel": R, "why": "..."}, ...],
     "ignore": [{"pattern": P, "why": "..."}, ...]}
read from the expected file's top-level key "_compare" (which is not itself compared), from
--table FILE, and from the command line (--tol, --ignore). A pattern is matched (fnmatch) against
the JSON pointer of a value, e.g. /regions/*/min_deviation_hz; '*' also crosses '/', so /artifacts/*
ignores everything below /artifacts. The first matching rule wins, in the order: command line,
--table, the expected file's "_compare"; a number no rule names gets the default (exact if no
table gives one). An ignored pointer is skipped with everything below it, and may be missing on
either side. Python's json module only.
"""
import fnmatch
import json
import math
import sys


def usage(msg):
    sys.stderr.write("compare_json.py: " + msg + "\n" + __doc__.split("\n\n")[0] + "\n")
    sys.exit(2)


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        usage("%s: %s" % (path, e))


class Rules:
    def __init__(self):
        self.tol = []      # (pattern, abs, rel)
        self.ignore = []   # patterns
        self.default = None

    def add_table(self, table, origin):
        if not isinstance(table, dict):
            usage("%s: the tolerance table must be an object" % origin)
        for t in table.get("tolerances", []):
            try:
                self.tol.append((t["pattern"], float(t.get("abs", 0.0)), float(t.get("rel", 0.0))))
            except (KeyError, TypeError, ValueError):
                usage("%s: a tolerance needs a pattern and numbers abs, rel: %r" % (origin, t))
        for i in table.get("ignore", []):
            self.ignore.append(i["pattern"] if isinstance(i, dict) else i)
        if self.default is None and "default" in table:
            d = table["default"]
            self.default = (float(d.get("abs", 0.0)), float(d.get("rel", 0.0)))

    def ignored(self, ptr):
        return any(fnmatch.fnmatchcase(ptr, p) for p in self.ignore)

    def tolerance(self, ptr):
        for p, a, r in self.tol:
            if fnmatch.fnmatchcase(ptr, p):
                return a, r, p
        a, r = self.default if self.default is not None else (0.0, 0.0)
        return a, r, "default"


def escape(key):
    return key.replace("~", "~0").replace("/", "~1")


def kind(v):
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    return "object"


def compare(a, b, ptr, rules, diffs, stats):
    if rules.ignored(ptr or "/"):
        stats["ignored"] += 1
        return
    ka, kb = kind(a), kind(b)
    if ka != kb:
        diffs.append("%s: got %s %s; expected %s %s" % (ptr or "/", ka, json.dumps(a)[:80], kb, json.dumps(b)[:80]))
        return
    if ka == "object":
        for key in sorted(set(a) | set(b)):
            if ptr == "" and key == "_compare":
                continue
            sub = ptr + "/" + escape(key)
            if key not in a or key not in b:
                if not rules.ignored(sub):
                    diffs.append("%s: %s" % (sub, "missing" if key not in a else "not in the answer file"))
                continue
            compare(a[key], b[key], sub, rules, diffs, stats)
    elif ka == "array":
        if len(a) != len(b):
            diffs.append("%s: %d elements; expected %d" % (ptr or "/", len(a), len(b)))
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, "%s/%d" % (ptr, i), rules, diffs, stats)
    elif ka == "number":
        stats["numbers"] += 1
        tol_abs, tol_rel, rule = rules.tolerance(ptr)
        if not (math.isfinite(a) and math.isfinite(b)):
            ok = a == b
        else:
            ok = abs(a - b) <= tol_abs + tol_rel * abs(b)
        if not ok:
            diffs.append("%s: got %r; expected %r (|diff| %.3g > abs %g + rel %g * |expected|, rule %s)"
                         % (ptr, a, b, abs(a - b) if math.isfinite(a - b) else float("nan"),
                            tol_abs, tol_rel, rule))
    else:
        stats["exact"] += 1
        if a != b:
            diffs.append("%s: got %s; expected %s" % (ptr or "/", json.dumps(a), json.dumps(b)))


def main(argv):
    pos, cli = [], {"tolerances": [], "ignore": []}
    table_files = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in ("--tol", "--ignore", "--table"):
            if i + 1 >= len(argv):
                usage(arg + " needs a value")
            val = argv[i + 1]
            i += 2
            if arg == "--ignore":
                cli["ignore"].append(val)
            elif arg == "--table":
                table_files.append(val)
            else:
                pat, eq, nums = val.rpartition("=")
                parts = nums.split(",")
                if not eq or not pat or len(parts) != 2:
                    usage("--tol PATTERN=ABS,REL; got " + val)
                try:
                    cli["tolerances"].append({"pattern": pat, "abs": float(parts[0]), "rel": float(parts[1])})
                except ValueError:
                    usage("--tol PATTERN=ABS,REL; got " + val)
        elif arg in ("-h", "--help"):
            print(__doc__)
            return 0
        else:
            pos.append(arg)
            i += 1
    if len(pos) != 2:
        usage("expected ACTUAL and EXPECTED")
    actual, expected = load(pos[0]), load(pos[1])
    rules = Rules()
    rules.add_table(cli, "the command line")
    for t in table_files:
        rules.add_table(load(t), t)
    if isinstance(expected, dict) and "_compare" in expected:
        rules.add_table(expected["_compare"], pos[1] + ": /_compare")
    diffs, stats = [], {"numbers": 0, "exact": 0, "ignored": 0}
    compare(actual, expected, "", rules, diffs, stats)
    if diffs:
        print("%s differs from %s in %d place%s:" % (pos[0], pos[1], len(diffs), "" if len(diffs) == 1 else "s"))
        for d in diffs:
            print("  " + d)
        return 1
    print("%s matches %s: %d numbers within tolerance, %d strings/booleans/nulls exact, %d fields ignored"
          % (pos[0], pos[1], stats["numbers"], stats["exact"], stats["ignored"]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
