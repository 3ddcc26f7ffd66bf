"""Reading the output folder of `ffr simulate` for the plot scripts."""
import csv
import json
import os


def read_run(folder):
    """Returns (columns: name -> list of floats from timeseries.csv, metrics.json as a dict,
    the MPC solve instants from mpc_log.csv or [] without an MPC)."""
    with open(os.path.join(folder, "timeseries.csv"), newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], [[float(x) for x in r] for r in rows[1:]]
    columns = {name: [r[i] for r in data] for i, name in enumerate(header)}
    with open(os.path.join(folder, "metrics.json")) as f:
        metrics = json.load(f)
    instants = []
    log = os.path.join(folder, "mpc_log.csv")
    if os.path.exists(log):
        with open(log, newline="") as f:
            instants = [float(r["t_s"]) for r in csv.DictReader(f)]
    return columns, metrics, instants
