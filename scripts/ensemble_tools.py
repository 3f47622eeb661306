"""What the ensemble scripts (verify_ensemble.py, pressure_precision.py) share: their command
line options, the mean and spread of an ensemble's figure, and writing the markdown table."""
import statistics
import sys


def arg(name, default):
    """The value after `name` on the command line, or `default`."""
    return sys.argv[sys.argv.index(name) + 1] if name in sys.argv else default


def spread(v):
    """Mean and sample standard deviation (0 for one value)."""
    return statistics.mean(v), statistics.stdev(v) if len(v) > 1 else 0.0


def write_table(path, lines):
    """Write the lines as a markdown file and print them."""
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    print(text)
