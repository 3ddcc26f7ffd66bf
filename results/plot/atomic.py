"""Atomic writes for the plot scripts: a temporary file in the same folder, then a rename."""
import os


def write_text(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def save_png(fig, path):
    fig.savefig(path + ".tmp", format="png")
    os.replace(path + ".tmp", path)
