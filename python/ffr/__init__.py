"""ffr for Python: the pipeline's stages on files or dicts (docs/python.md).

    import ffr
    model = ffr.build_model("configs/ksa-2030.json")        # model["A"] is a numpy array
    reduced = ffr.reduce_model("configs/ksa-2030.json")
    primary = ffr.design_primary("configs/ksa-2030.json", settings="configs/primary/ksa-2030-ufls.json")
    controller = ffr.design_controller(reduced, primary, "configs/mpc/ksa-2030.json")
    run = ffr.simulate("configs/scenarios/s4-central.json", primary=primary, controller=controller)
    run["t"], run["timeseries"]["df_Central_hz"], run["metrics"]["regions"][0]["min_deviation_hz"]

Every input is a path (str or os.PathLike, read as the command line reads it: relative to the
working directory, messages naming it as given) or a dict holding the JSON document (an input
file's or an artifact as these functions return it). Each stage runs the library code of the
command of the same name (C++, module ffr._ffr) and returns its artifact as a dict: the JSON
document with every matrix (an array of rows, a packed base64 matrix, or a large sparse matrix
stored by its nonzero entries, "encoding": "coo") as a numpy array.

Bad input raises ffr.InputError (a ValueError) and a numerical failure ffr.NumericalError (a
RuntimeError), with the one-line message the command line prints after "error: ".
"""
import base64
import csv
import json
import os
import tempfile

import numpy as np

from ._ffr import InputError, NumericalError  # noqa: F401  (re-exported)
from . import _ffr

__all__ = ["build_model", "reduce_model", "design_primary", "design_controller", "simulate",
           "InputError", "NumericalError", "PackedArray", "SparseArray", "to_json"]

_PACKED = "base64-f64le-rowmajor"
_COO = "coo"


class PackedArray(np.ndarray):
    """A matrix the artifact stores packed (base64 of little-endian doubles, row-major, as the
    controller's QP data); to_json writes it back packed, so that the artifact's payload hash
    still holds when it is passed to the next stage."""


class SparseArray(np.ndarray):
    """A large, mostly zero matrix the artifact stores by its nonzero entries ("encoding": "coo":
    0-based "row", "col" and "value" lists in row-major order); here a dense numpy array, which
    to_json writes back the same way (its nonzero entries), for the payload hash's sake."""


def _is_matrix(v):
    return (isinstance(v, list) and len(v) > 0 and all(isinstance(r, list) for r in v)
            and len({len(r) for r in v}) == 1 and len(v[0]) > 0
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for r in v for x in r))


def _from_json(v):
    if isinstance(v, dict):
        if v.get("encoding") == _PACKED and set(v) == {"rows", "cols", "encoding", "data"}:
            a = np.frombuffer(base64.b64decode(v["data"]), dtype="<f8").astype(float)
            return a.reshape(v["rows"], v["cols"]).view(PackedArray)
        if v.get("encoding") == _COO and set(v) == {"rows", "cols", "encoding", "row", "col", "value"}:
            a = np.zeros((v["rows"], v["cols"]))
            a[np.asarray(v["row"], dtype=int), np.asarray(v["col"], dtype=int)] = v["value"]
            return a.view(SparseArray)
        return {k: _from_json(x) for k, x in v.items()}
    if _is_matrix(v):
        return np.array(v, dtype=float)
    if isinstance(v, list):
        return [_from_json(x) for x in v]
    return v


def _to_plain(v):
    if isinstance(v, PackedArray):
        a = np.ascontiguousarray(np.asarray(v, dtype="<f8"))
        return {"rows": int(a.shape[0]), "cols": int(a.shape[1]), "encoding": _PACKED,
                "data": base64.b64encode(a.tobytes()).decode("ascii")}
    if isinstance(v, SparseArray):
        a = np.asarray(v, dtype=float)
        i, j = np.nonzero(a)  # row-major order
        return {"rows": int(a.shape[0]), "cols": int(a.shape[1]), "encoding": _COO,
                "row": i.tolist(), "col": j.tolist(), "value": a[i, j].tolist()}
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _to_plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_to_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def to_json(document):
    """The JSON text of a dict these functions return (numpy arrays as ffr writes them)."""
    return json.dumps(_to_plain(document), indent=1, allow_nan=False)


def _path(obj, tmp, name, absolute_keys=()):
    """A path for `obj`: itself if it is one, else the dict written into `tmp` as `name`."""
    if obj is None:
        return ""
    if isinstance(obj, (str, os.PathLike)):
        return os.fspath(obj)
    if not isinstance(obj, dict):
        raise TypeError(f"{name}: expected a path or a dict, got {type(obj).__name__}")
    doc = _to_plain(obj)
    # Paths inside a dict are relative to the working directory (a dict has no folder of its
    # own); the file written here holds them absolute.
    for keys in absolute_keys:
        node = doc
        for k in keys[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
        if isinstance(node, dict) and isinstance(node.get(keys[-1]), str):
            node[keys[-1]] = os.path.abspath(node[keys[-1]])
    if isinstance(doc.get("profiles"), list):
        for p in doc["profiles"]:
            if isinstance(p, dict) and isinstance(p.get("file"), str):
                p["file"] = os.path.abspath(p["file"])
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(json.dumps(doc, indent=1, allow_nan=False))
    return path


class _Session:
    """A temporary folder for the dicts of one call; messages about them name the dict
    ("<scenario dict>: /duration_s: got -1; ...") rather than its temporary file."""

    def __enter__(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="ffr-")
        self.dir = self._tmp.name
        return self

    def path(self, obj, name, absolute_keys=()):
        return _path(obj, self.dir, name + ".json", absolute_keys)

    def __exit__(self, kind, error, trace):
        try:
            if isinstance(error, (InputError, NumericalError)) and error.args:
                message = str(error.args[0])
                for f in sorted(os.listdir(self.dir), key=len, reverse=True):
                    message = message.replace(os.path.join(self.dir, f), f"<{f[:-5]} dict>")
                if message != error.args[0]:
                    raise type(error)(message).with_traceback(trace) from None
        finally:
            self._tmp.cleanup()
        return False


def build_model(grid):
    """ffr build-model: the full-order model (ffr.model/1) of an ffr.grid/1 grid."""
    with _Session() as s:
        return _from_json(json.loads(_ffr.build_model(s.path(grid, "grid"))))


def reduce_model(grid, settings=None, order=None):
    """ffr reduce-model: the reduced model (ffr.reduced/1); settings an ffr.reduction/1 file or
    dict, order the --order override."""
    with _Session() as s:
        text = _ffr.reduce_model(s.path(grid, "grid"), s.path(settings, "reduction"), int(order or 0))
        return _from_json(json.loads(text))


def design_primary(grid, settings=None, starts=None, seed=None):
    """ffr design-primary: the primary design (ffr.primary/1); settings an ffr.primary-design/1
    file or dict; starts and seed the --starts and --seed overrides."""
    with _Session() as s:
        text = _ffr.design_primary(s.path(grid, "grid"), s.path(settings, "primary-design"),
                                   int(starts or 0), -1 if seed is None else int(seed))
        return _from_json(json.loads(text))


def design_controller(reduced, primary, mpc, reference_solve=True):
    """ffr design-controller: the frozen observer and MPC (ffr.controller/1) from a reduced model,
    a primary design and ffr.mpc/1 settings (each a path or a dict)."""
    with _Session() as s:
        text = _ffr.design_controller(s.path(reduced, "reduced"), s.path(primary, "primary"),
                                      s.path(mpc, "mpc"), bool(reference_solve))
        return _from_json(json.loads(text))


def _read_csv(path):
    """A CSV file of ffr as {column: numpy array} (a column that is not numeric: a list of str)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] if j < len(r) else "" for r in body]
        try:
            out[name] = np.array([float(x) if x != "" else np.nan for x in col])
        except ValueError:
            out[name] = col
    return out


def simulate(scenario, primary=None, controller=None, grid=None, output_dir=None):
    """ffr simulate: runs an ffr.scenario/1 scenario (path or dict). primary, controller and grid
    replace the scenario's (--primary, --controller, --grid; paths or dicts). The run folder is
    output_dir if given (replaced as a whole, as ffr does), else a temporary one. Returns a dict:
    "metrics" (metrics.json), "t" (s), "timeseries" ({column of timeseries.csv: numpy array}),
    "mpc_log" (mpc_log.csv likewise, None without an MPC) and "report" (the printed table)."""
    with _Session() as s:
        out = os.fspath(output_dir) if output_dir is not None else os.path.join(s.dir, "run")
        report = _ffr.simulate(
            s.path(scenario, "scenario", absolute_keys=[("grid",), ("control", "primary"), ("control", "controller")]),
            out, s.path(grid, "grid"), s.path(primary, "primary"), s.path(controller, "controller"))
        with open(os.path.join(out, "metrics.json")) as f:
            metrics = json.load(f)
        series = _read_csv(os.path.join(out, "timeseries.csv"))
        log = os.path.join(out, "mpc_log.csv")
        return {"metrics": metrics, "t": series.get("t_s"), "timeseries": series,
                "mpc_log": _read_csv(log) if os.path.exists(log) else None, "report": report}
