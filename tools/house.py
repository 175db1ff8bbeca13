#!/usr/bin/env python3
"""The house of the code: its rooms (modules), floors (levels of the dependency graph), arrows
(imports between rooms) and circles (rooms that import each other, directly or round about).

    python tools/house.py [--json] [--edges]

Python: every module of ``isofmu`` (``fmu_src/`` is ``isofmu.fmu``), with every import it makes,
lazy ones inside functions included (a circle a lazy import hides is still a circle). C: every
source and header of ``fmu_src/native/`` with its ``#include "..."`` lines (a .c file and its own
header are one room). A floor is a level of the graph once circles are contracted: floor 0
imports nothing of the project, floor k imports something on floor k - 1 at most.
tests/test_house.py asserts there are no circles.
"""

import ast
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"isofmu": ROOT / "isofmu", "isofmu.fmu": ROOT / "fmu_src"}


def python_modules():
    """{module name: path} of every module of the package (isofmu.fmu from fmu_src/)."""
    out = {}
    for package, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            parts = list(rel.parts)
            if package == "isofmu" and parts and parts[0] == "fmu":
                continue
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package] + parts)] = path
    return out


def _resolve(module, path, level, name):
    """The absolute name of a relative import in module (at path)."""
    base = module.split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[:len(base) - (level - 1)] if level > 1 else base
    return ".".join(base + ([name] if name else []))


def python_arrows(modules):
    """{module: set of modules it imports} within the project."""
    arrows = {}
    for module, path in modules.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text("utf-8"), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = (_resolve(module, path, node.level, node.module) if node.level
                        else node.module or "")
                subs = [f"{base}.{a.name}" for a in node.names]
                # "from .fmu import kernel" imports the module kernel, not the package's body
                names = [s if s in modules else base for s in subs]
            for name in names:
                while name and name not in modules:  # a name inside a module: the module
                    name = name.rpartition(".")[0]
                if name and name != module and name in modules:
                    targets.add(name)
        # a package's __init__ is imported by every import of its modules: not an arrow
        arrows[module] = {t for t in targets if not module.startswith(t + ".")}
    return arrows


def c_rooms():
    """{room: set of rooms it includes} of fmu_src/native (x.c and x.h are the room x). Only
    the folder's own headers are arrows: the FMI standard's fmi2Functions.h (fmpy's c-code)
    is not the room fmi2Functions (the native structure's face), nor are generated headers
    (interface.h, ...) rooms."""
    folder = ROOT / "fmu_src" / "native"
    own = {path.stem for path in folder.glob("*.h")}
    arrows = {}
    for path in sorted(folder.glob("*.[ch]")):
        room = path.stem
        targets = arrows.setdefault(room, set())
        for line in path.read_text("utf-8").splitlines():
            m = re.match(r'\s*#\s*include\s+"([^"]+)\.h"', line)
            if m and m.group(1) != room and m.group(1) in own:
                targets.add(m.group(1))
    return arrows


def circles(arrows):
    """The strongly connected components with more than one room (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(arrows.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))
    sys.setrecursionlimit(10000)
    for v in sorted(arrows):
        if v not in index:
            visit(v)
    return out


def floors(arrows):
    """{room: floor}: 0 for a room importing nothing of the project, else one above the highest
    room it imports (rooms of one circle share a floor)."""
    comp_of = {}
    for comp in circles(arrows):
        for v in comp:
            comp_of[v] = tuple(comp)
    memo = {}

    def floor(v, seen=()):
        key = comp_of.get(v, (v,))
        if key in memo:
            return memo[key]
        below = [w for u in key for w in arrows.get(u, ()) if comp_of.get(w, (w,)) != key]
        memo[key] = 1 + max((floor(w) for w in below), default=-1)
        return memo[key]
    return {v: floor(v) for v in arrows}


def packages(arrows):
    """The arrows between the rooms' packages (isofmu.studies, isofmu.fmu, ...; a module of
    isofmu itself, as isofmu.cli, is its own package): the floors a reader sees first."""
    def package(module):
        parts = module.split(".")
        return ".".join(parts[:2])
    out = {}
    for v, targets in arrows.items():
        out.setdefault(package(v), set()).update(package(w) for w in targets
                                                 if package(w) != package(v))
    return out


def survey(arrows):
    levels = floors(arrows)
    return {"rooms": len(arrows), "floors": 1 + max(levels.values(), default=-1),
            "arrows": sum(len(t) for t in arrows.values()), "circles": circles(arrows)}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    python = python_arrows(python_modules())
    c = c_rooms()
    report = {"python": survey(python), "python packages": survey(packages(python)),
              "c": survey(c)}
    if "--json" in argv:
        print(json.dumps(report, indent=1))
    else:
        for side, s in report.items():
            print(f"{side}: {s['rooms']} rooms on {s['floors']} floors, {s['arrows']} arrows, "
                  f"{len(s['circles'])} circles" + "".join(f"\n  circle: {' <-> '.join(c)}"
                                                           for c in s["circles"]))
    if "--edges" in argv:
        levels = floors(python)
        for v in sorted(python, key=lambda v: (levels[v], v)):
            print(f"{levels[v]:2d} {v}: {', '.join(sorted(python[v]))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
