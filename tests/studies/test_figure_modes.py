"""Figures only where asked (issue 23): ``--no-figures`` / ``[report] figures = "none"`` write
no figure and never import matplotlib; the lean default writes the SVG only (what report.html
embeds); "all" adds the PNG; a bad mode is one line."""

import subprocess
import sys

from helpers import ELCENTRO, isofmu_run, summary_of, write_scenario

SCENARIO = f"""
[scenario]
name = "modes"
[ground_motion]
record = "{ELCENTRO}"
[simulation]
stop_time = 2.0
{{report}}
[[case]]
name = "isolated"
"""


def figures_in(out):
    return sorted(p.name for p in out.iterdir() if p.suffix in (".svg", ".png"))


def test_no_figures_never_imports_matplotlib(tmp_path, fmu_path):
    path = write_scenario(tmp_path, SCENARIO.format(report=""))
    out = tmp_path / "out"
    code = ("import sys; from isofmu import cli; "
            f"rc = cli.main(['run', {str(path)!r}, '--quiet', '--no-figures', '--out', "
            f"{str(out)!r}, '--fmu', {str(fmu_path)!r}]); "
            "print(rc, 'matplotlib' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split()[-2:] == ["0", "False"], done.stdout + done.stderr
    assert figures_in(out) == [] and (out / "report.html").exists()
    assert not [f for f in summary_of(out)["files"] if f.endswith((".svg", ".png"))]


def test_lean_default_all_and_the_scenarios_switch(tmp_path, fmu_path):
    outs = {}
    for name, report, extra in (("lean", "", ()), ("all", "", ("--figures", "all")),
                                ("none", '[report]\nfigures = "none"', ()),
                                ("cli", '[report]\nfigures = "none"', ("--figures", "lean"))):
        path = write_scenario(tmp_path, SCENARIO.format(report=report), f"{name}.toml")
        outs[name] = tmp_path / name
        assert isofmu_run(path, "--quiet", "--out", outs[name], "--fmu", fmu_path,
                          *extra) == 0
    lean, full = figures_in(outs["lean"]), figures_in(outs["all"])
    assert lean and all(f.endswith(".svg") for f in lean)
    assert full == sorted(lean + [f[:-4] + ".png" for f in lean])
    assert figures_in(outs["none"]) == []
    assert figures_in(outs["cli"]) == lean  # the command line wins over the scenario
    for f in lean:  # the SVG is the same whether or not a PNG is written beside it
        assert (outs["lean"] / f).read_bytes() == (outs["all"] / f).read_bytes()


def test_a_bad_figures_mode_is_one_line(tmp_path, capsys):
    path = write_scenario(tmp_path, SCENARIO.format(report='[report]\nfigures = "some"'))
    assert isofmu_run(path, "--quiet", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert "figures = 'some'" in err and len(err.splitlines()) == 1


def test_figures_drawn_side_by_side_are_the_bytes_drawn_in_turn(tmp_path, fmu_path, monkeypatch):
    """figures.drawn forks two workers for a run's figures: the files, their order in the
    summary and report.html are those of drawing every figure in this process (WORKERS = 1)."""
    import os
    from isofmu.results import figures
    assert len(os.sched_getaffinity(0)) >= 2  # else nothing forks and this proves nothing
    path = write_scenario(tmp_path, SCENARIO.format(report="") + '[[case]]\nname = "fixed"\n'
                          'fixed_base = true\n')
    outs = {}
    for workers in (1, 2):
        monkeypatch.setattr(figures, "WORKERS", workers)
        outs[workers] = tmp_path / f"w{workers}"
        assert isofmu_run(path, "--quiet", "--out", outs[workers], "--fmu", fmu_path) == 0
    names = figures_in(outs[1])
    assert len(names) >= 6 and figures_in(outs[2]) == names
    for name in names + ["report.html"]:
        assert (outs[1] / name).read_bytes() == (outs[2] / name).read_bytes(), name
    assert summary_of(outs[1])["files"] == summary_of(outs[2])["files"]
