#!/usr/bin/env python3
"""corrupt.py BASE PATCH OUT [TEMPLATE TEMPLATE_OUT]: writes OUT, a copy of the JSON file BASE
broken as the one-line JSON file PATCH says, for the malformed-input corpus (tests/data/malformed).

PATCH is an object with one operation:
  {"truncate_at": "TEXT"}           BASE's text (as re-written here) cut just before the first TEXT
  {"set": "/ptr", "raw": "TEXT"}    the value at JSON pointer /ptr replaced by TEXT, verbatim (so
                                    TEXT may be anything: 1e999, NaN, "12", [[1,2],[3]], ...)
  {"duplicate": "/ptr"}             the member at /ptr written twice in its object (the copy last)
  {"delete": "/ptr"}                the member at /ptr removed
  {"scale": "/ptr", "factor": F}    every number of the matrix at /ptr (nested arrays, or packed
                                    base64-f64le-rowmajor) multiplied by F; with "index": I only
                                    its I-th entry in row-major order (an in-range edit)
  {"set_entry": "/ptr", "index": I, "value": V}  the I-th entry of that matrix set to V (a
                                    number, or "inf" / "-inf")
and "note" (ignored). With "rehash": true, OUT's /payload_hash_sha256 is recomputed after the
operation (payload_hash.py), so that the copy is consistent, as if ffr had written it, and fails
on the check behind the hash (another grid, reordered regions); OUT must then be valid JSON.
Without it, an in-range edit is refused by the payload hash. BASE is re-written with one-space indentation first, so that the output
does not depend on how BASE happened to be formatted. With TEMPLATE, TEMPLATE_OUT is TEMPLATE's
text with @OUT@ replaced by OUT's file name (a scenario that names the corrupted controller).
"""
import base64
import json
import os
import struct
import sys

from payload_hash import KEY, payload_hash

RAW = "@@corrupt-raw@@"
DUP = "@@corrupt-duplicate@@"


def walk(doc, pointer):
    """The container holding the member at `pointer`, and that member's key or index."""
    parts = [p.replace("~1", "/").replace("~0", "~") for p in pointer.split("/")[1:]]
    node = doc
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    return node, (int(last) if isinstance(node, list) else last)


def edit_matrix(m, index, fn):
    """Applies fn to the entries of the matrix m (nested arrays or packed) in place; only to the
    index-th (row-major) if index is not None."""
    if isinstance(m, dict):
        raw = base64.b64decode(m["data"])
        vals = list(struct.unpack("<%dd" % (len(raw) // 8), raw))
        for i in range(len(vals)):
            if index is None or i == index:
                vals[i] = fn(vals[i])
        m["data"] = base64.b64encode(struct.pack("<%dd" % len(vals), *vals)).decode("ascii")
        return
    k = 0
    for row in m:
        for j in range(len(row)):
            if index is None or k == index:
                row[j] = fn(row[j])
            k += 1


def main():
    base, patch_path, out = sys.argv[1:4]
    with open(base) as f:
        doc = json.load(f)
    with open(patch_path) as f:
        patch = json.load(f)
    patch.pop("note", None)
    rehash = patch.pop("rehash", False)
    ops = set(patch) - {"raw", "factor", "index", "value"}
    if len(ops) != 1:
        sys.exit(f"{patch_path}: expected exactly one operation, got {sorted(ops)}")
    op = ops.pop()
    if op == "truncate_at":
        text = json.dumps(doc, indent=1)
        cut = text.find(patch[op])
        if cut < 0:
            sys.exit(f"{patch_path}: {patch[op]!r} is not in {base}")
        text = text[:cut]
    elif op == "set":
        node, key = walk(doc, patch[op])
        if isinstance(node, dict) and key not in node:
            sys.exit(f"{patch_path}: {patch[op]} is not in {base}")
        node[key] = RAW
        text = json.dumps(doc, indent=1).replace(json.dumps(RAW), patch["raw"])
    elif op == "duplicate":
        node, key = walk(doc, patch[op])
        node[DUP] = node[key]
        text = json.dumps(doc, indent=1).replace(json.dumps(DUP), json.dumps(key))
    elif op == "delete":
        node, key = walk(doc, patch[op])
        del node[key]
        text = json.dumps(doc, indent=1)
    elif op in ("scale", "set_entry"):
        node, key = walk(doc, patch[op])
        if op == "scale":
            f = float(patch["factor"])
            edit_matrix(node[key], patch.get("index"), lambda x: x * f)
        else:
            v = float(patch["value"])
            edit_matrix(node[key], patch["index"], lambda x: v)
        text = json.dumps(doc, indent=1)
    else:
        sys.exit(f"{patch_path}: unknown operation {op!r}")
    if rehash:
        doc = json.loads(text)
        doc[KEY] = payload_hash(doc)
        text = json.dumps(doc, indent=1)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        f.write(text)
    if len(sys.argv) == 6:
        with open(sys.argv[4]) as f:
            template = f.read()
        with open(sys.argv[5], "w") as f:
            f.write(template.replace("@OUT@", os.path.basename(out)))


if __name__ == "__main__":
    main()
