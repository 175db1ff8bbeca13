"""Run a command N times and count its exit codes (pythonfmu 0.7.0's exit-time fault: README,
"pythonfmu 0.7.0 faults the FMU works around").

    python tools/exit_census.py N [--jobs J] -- COMMAND ARGS...

Prints one line per exit code with its count; the exit status is 0 when every run exited 0.
A "{i}" in an argument is replaced by the run's number (e.g. a per-run --out folder); without
it every run uses the same arguments (as the issue's "one --out name" case).
"""

import argparse
import collections
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor


def census(n, command, jobs=4):
    def one(i):
        args = [a.replace("{i}", str(i)) for a in command]
        return subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True).returncode
    with ThreadPoolExecutor(jobs) as pool:
        return collections.Counter(pool.map(one, range(n)))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if "--" not in argv:
        sys.exit("usage: python tools/exit_census.py N [--jobs J] -- COMMAND ARGS...")
    cut = argv.index("--")
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("n", type=int)
    p.add_argument("--jobs", type=int, default=4)
    a = p.parse_args(argv[:cut])
    command = argv[cut + 1:]
    counts = census(a.n, command, a.jobs)
    for code, count in sorted(counts.items()):
        print(f"exit {code}: {count} of {a.n}")
    return 0 if set(counts) == {0} else 1


if __name__ == "__main__":
    sys.exit(main())
