"""Reading the output folder of `ffr simulate` for the plot scripts."""
import csv
import json
import os
import re


def column(key):
    """A column name as ffr writes it: a region or tie-line name inside it has every character
    other than letters, digits and '_' as '_' (docs/outputs.md §1), e.g. ptie_Central_Eastern_pu
    for the line Central-Eastern. The mapping is idempotent."""
    return re.sub(r"[^A-Za-z0-9_]", "_", key)


class Columns(dict):
    """timeseries.csv's columns by name; looked up by a name built from a grid name
    (f"ptie_{line}_pu"), which column() maps to the name in the file."""

    def __getitem__(self, key):
        return dict.__getitem__(self, column(key))

    def __contains__(self, key):
        return dict.__contains__(self, column(key))

    def get(self, key, default=None):
        return dict.get(self, column(key), default)


def read_run(folder):
    """Returns (columns: name -> list of floats from timeseries.csv, metrics.json as a dict,
    the MPC solve instants from mpc_log.csv or [] without an MPC)."""
    npy = os.path.join(folder, "timeseries.npy")
    if os.path.exists(npy):  # ffr simulate --timeseries npy
        import numpy as np
        data = np.load(npy)
        columns = Columns({name: [float(x) for x in data[name]] for name in data.dtype.names})
        return columns, read_metrics(folder), read_instants(folder)
    with open(os.path.join(folder, "timeseries.csv"), newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    columns = Columns({name: [r[i] for r in data] for i, name in enumerate(header)})
    return columns, read_metrics(folder), read_instants(folder)


def read_metrics(folder):
    with open(os.path.join(folder, "metrics.json")) as f:
        return json.load(f)


def read_instants(folder):
    """The MPC solve (SCADA) instants of mpc_log.csv, or [] for a run without an MPC."""
    log = os.path.join(folder, "mpc_log.csv")
    if not os.path.exists(log):
        return []
    with open(log, newline="") as f:
        return [float(r["t_s"]) for r in csv.DictReader(f)]


class Run:
    """A run folder as numpy arrays: cols[name] (timeseries.csv), metrics, instants, regions."""

    def __init__(self, folder):
        import numpy as np  # only the figures need numpy
        self.folder = folder
        npy = os.path.join(folder, "timeseries.npy")
        if os.path.exists(npy):  # ffr simulate --timeseries npy
            data = np.load(npy)
            self.cols = Columns({h: np.asarray(data[h]) for h in data.dtype.names})
        else:
            path = os.path.join(folder, "timeseries.csv")
            with open(path, newline="") as f:
                header = f.readline().strip().split(",")
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
            self.cols = Columns({h: data[:, i] for i, h in enumerate(header)})
        self.t = self.cols["t_s"]
        self.metrics = read_metrics(folder)
        self.instants = read_instants(folder)
        self.regions = [r["name"] for r in self.metrics["regions"]]
        self.closed_loop = f"mu_{self.regions[0]}_pu" in self.cols

    def df(self, region):
        return self.cols[f"df_{region}_hz"]

    def events(self, fraction=0.1):
        """The load events read from the true disturbance dp_<region>_pu: (time, region, change
        in pu) where a region's ΔP changes between two samples by more than `fraction` of the
        run's largest |ΔP| (the value before t_0 is 0). Noise (scenario `noise`) changes far less."""
        import numpy as np
        out = []
        scale = max(float(np.max(np.abs(self.cols[f"dp_{r}_pu"]))) for r in self.regions)
        if scale == 0.0:
            return out
        for r in self.regions:
            dp = np.concatenate([[0.0], self.cols[f"dp_{r}_pu"]])
            for k in np.nonzero(np.abs(np.diff(dp)) > fraction * scale)[0]:
                out.append((float(self.t[k]), r, float(dp[k + 1] - dp[k])))
        return sorted(out)
