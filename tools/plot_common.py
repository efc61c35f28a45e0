"""What the plotting scripts of fluidbed-mixing share: matplotlib (or a clear message), reading the tool's CSV
files, and turning their cells into numbers. Imported by plot_mixing.py, plot_bubbles.py and plot_pictures.py,
which sit beside it (also in an installed share/fluidbed/tools)."""
import csv
import os
import sys


def pyplot(script):
    """matplotlib.pyplot on the Agg backend; without matplotlib, a message naming the package and exit 3 (which
    fluidbed-mixing reports as 'plots skipped', the CSV files being complete without them)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.stderr.write("%s: matplotlib is not installed (apt-get install python3-matplotlib); no plots made, "
                         "the CSV files are unchanged\n" % script)
        sys.exit(3)
    return plt


def read_csv(path):
    """The rows of a CSV file with a header line as dicts; [] when the file does not exist."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def key_values(path):
    """A two-column key,value CSV (run_info.csv, slice_info.csv) as a dict."""
    return {r["key"]: r["value"] for r in read_csv(path)}


def number(text):
    """A CSV cell as a float, or None when it is empty, not a number, or not finite."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if v == v and abs(v) != float("inf") else None


def pressure_bar(text):
    """gas_pressure from the case parameters [Pa] in bar, or None."""
    v = number(text)
    return None if v is None else v / 1e5
