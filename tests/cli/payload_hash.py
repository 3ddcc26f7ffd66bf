#!/usr/bin/python3
"""payload_hash.py FILE...: recomputes each artifact's /payload_hash_sha256 in place, as ffr's
writers compute it (io::payload_hash, docs/hardening.md section 7), so that a test can make an
artifact that is consistent but wrong in another way (made for another grid, regions reordered)
and reach the check behind the payload hash. `payload_hash(doc)` is also imported by corrupt.py.

The hash is SHA-256 of the canonical text of the document without payload_hash_sha256 (and,
in primary.json, without every /regions/*/starts/*/time_s): object keys in byte order, no white
space, strings as JSON strings (UTF-8 as is), every number as the double it denotes in %.17g.
"""
import hashlib
import json
import sys

KEY = "payload_hash_sha256"


def canonical(v):
    if isinstance(v, dict):
        keys = sorted(v, key=lambda k: k.encode("utf-8"))
        return "{" + ",".join(json.dumps(k, ensure_ascii=False) + ":" + canonical(v[k]) for k in keys) + "}"
    if isinstance(v, list):
        return "[" + ",".join(canonical(x) for x in v) + "]"
    if v is True:
        return "true"
    if v is False:
        return "false"
    if v is None:
        return "null"
    if isinstance(v, (int, float)):
        return "%.17g" % float(v)
    return json.dumps(v, ensure_ascii=False)


def sha256(data):
    return hashlib.sha256(data).hexdigest()


def payload_hash(doc):
    d = {k: v for k, v in doc.items() if k != KEY}
    if d.get("schema") == "ffr.primary/1":
        d = json.loads(json.dumps(d))
        for r in d.get("regions", []):
            for st in r.get("starts", []) if isinstance(r, dict) else []:
                if isinstance(st, dict):
                    st.pop("time_s", None)
    return sha256(canonical(d).encode("utf-8"))


def main():
    for path in sys.argv[1:]:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        doc[KEY] = payload_hash(doc)
        with open(path, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=1, ensure_ascii=False)


if __name__ == "__main__":
    main()
