"""report.html (issue 12, section 4): one self-contained file, rendered by a real browser
(headless Chromium) without a console message or a broken image, holding the numbers an
engineer files, compared here with independent references (scipy expm responses, numpy
eigenvalues of eq. 22.11), and made again from a results folder by `isofmu report`."""

import json
import math
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest

from helpers import ELCENTRO_SCENARIO, reference_outputs
from helpers import elcentro_run as run  # noqa: F401 (the fixture, under this module's name)
from helpers import isofmu_run as isofmu
from isofmu import cli
from reference import TABLE_22_2, mck

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="no chromium here (Debian: "
                                    "apt-get install chromium)")

#: injected into a copy of the report (the report itself runs no script): every error event
#: (capture phase: also images that fail to load) and, after load, every image that is not
#: decoded, written into the DOM that --dump-dom prints
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', function (e) {
  var t = e.target || {};
  window.__errors.push(e.message || ('cannot load ' + t.tagName + ' ' + (t.alt || '')));
}, true);
window.addEventListener('load', function () {
  var broken = [], imgs = document.images;
  for (var i = 0; i < imgs.length; i++) {
    if (!imgs[i].complete || imgs[i].naturalWidth === 0) broken.push(imgs[i].alt);
  }
  var out = document.createElement('pre');
  out.id = 'probe';
  out.textContent = JSON.stringify({images: imgs.length, broken: broken,
                                    errors: window.__errors});
  document.body.appendChild(out);
});
</script>"""


def render(page, tmp_path):
    """Chromium's view of ``page`` (HTML text) with the probe: (probe result, console lines)."""
    path = tmp_path / "probed.html"
    # the probe is the one script allowed: the report's own policy stays otherwise as it is
    page = page.replace("default-src 'none';", "default-src 'none'; script-src 'unsafe-inline';")
    path.write_text(page.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    proc = subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox",
                           "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000",
                           "--dump-dom", path.as_uri()],
                          capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="probe">(.*?)</pre>', proc.stdout, re.S)
    assert m, (proc.returncode, proc.stderr[-2000:])
    console = [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]
    import html
    return json.loads(html.unescape(m.group(1))), console


class Page(HTMLParser):
    """Tags, attributes and the text of every table cell (rows of each table)."""

    def __init__(self, text):
        super().__init__()
        self.tags, self.tables, self._cell = [], [], None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def value(cell):
    """The first number of a cell ('1.9498 m/s² at 5.74 s', '5.9082 × 10⁵ kN')."""
    sup = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
    m = re.match(r"\s*(-?[0-9.]+)(?:\s*×\s*10([⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+))?", cell.replace("\u202f", " "))
    assert m, cell
    return float(m.group(1)) * (10 ** int(m.group(2).translate(sup)) if m.group(2) else 1)


def test_the_report_is_one_self_contained_file(run):
    """Nothing is fetched: no script, no link, no frame, every image a data: URI, a policy
    that makes the browser refuse anything else."""
    out, summary = run
    assert "report.html" in summary["files"]
    text = (out / "report.html").read_text("utf-8")
    page = Page(text)
    tags = {t for t, _ in page.tags}
    assert not tags & {"script", "link", "iframe", "object", "embed", "base"}
    images = [a["src"] for t, a in page.tags if t == "img"]
    assert images and all(src.startswith("data:image/") for src in images)
    assert not [v for _, a in page.tags for k, v in a.items() if k in ("href", "src")
                and v and not v.startswith("data:")]
    csp = [a["content"] for t, a in page.tags if t == "meta" and
           a.get("http-equiv") == "Content-Security-Policy"]
    assert csp == ["default-src 'none'; img-src data:; style-src 'unsafe-inline'"]
    # every figure of the folder is in it, once
    assert len(images) == len(list(out.glob("*.svg")))


@needs_chromium
def test_chromium_renders_it_without_errors_or_broken_images(run, tmp_path):
    out, _ = run
    result, console = render((out / "report.html").read_text("utf-8"), tmp_path)
    assert result["images"] == len(list(out.glob("*.svg"))) and result["images"] >= 7
    assert result["broken"] == [] and result["errors"] == []
    assert console == []


@needs_chromium
def test_the_probe_sees_a_broken_and_a_foreign_image(run, tmp_path):
    """The check above can fail: a corrupt image and one from elsewhere (refused by the
    report's policy, with a console message) are both reported."""
    out, _ = run
    page = (out / "report.html").read_text("utf-8").replace(
        "</main>", '<img src="data:image/png;base64,iVBORw0KGgo=" alt="corrupt">'
                   '<img src="http://127.0.0.1:9/x.png" alt="foreign"></main>')
    result, console = render(page, tmp_path)
    assert sorted(result["broken"]) == ["corrupt", "foreign"]
    assert any("Content Security Policy" in line for line in console)


@needs_chromium
def test_a_screenshot_of_the_report_is_not_blank(run, tmp_path):
    from PIL import Image
    out, _ = run
    shot = tmp_path / "report.png"
    subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox",
                    "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1200,2400",
                    (out / "report.html").as_uri()], capture_output=True, timeout=120)
    with Image.open(shot) as im:
        assert im.size == (1200, 2400)
        assert np.std(np.asarray(im.convert("L"))) > 20


def table_with(page, header):
    return next(t for t in page.tables if t and t[0] and t[0][0] == header)


def test_the_peaks_and_reduction_ratios_are_the_references(run, elcentro_scaled):
    """The peaks table shows scipy's peaks of both cases (5 digits, base shear in kN) and
    the isolated/fixed ratio of each."""
    out, _ = run
    page = Page((out / "report.html").read_text("utf-8"))
    rows = {r[0]: r[1:] for r in table_with(page, "output")[1:]}
    ref = {}
    for fixed in (False, True):
        _, o = reference_outputs(elcentro_scaled[1], fixed)
        ref[fixed] = {"Structure absolute acceleration [m/s²]":
                          np.max(np.abs(o["structure.acceleration"])),
                      "Equipment absolute acceleration [m/s²]":
                          np.max(np.abs(o["equipment.acceleration"])),
                      "Base shear (superstructure on base mat) [kN]":
                          np.max(np.abs(o["structure.base_shear"])) / 1e3}
    for name in ref[False]:
        cells = rows[name]
        assert value(cells[0]) == pytest.approx(ref[False][name], rel=1e-4), name
        assert value(cells[1]) == pytest.approx(ref[True][name], rel=1e-4), name
        if len(cells) > 2:  # the reduction ratio, once the summary has it
            assert value(cells[2]) == pytest.approx(ref[False][name] / ref[True][name],
                                                    abs=1e-3), name
    base = rows["Base mat displacement relative to the ground [m]"]
    assert base[1] == "—"  # a fixed base has none


def test_the_modal_tables_are_the_eigenvalues(run):
    """Periods, participation factors and effective masses of each case from numpy's
    generalised eigenproblem of eq. 22.11 (22.14 for the fixed base)."""
    import scipy.linalg
    out, _ = run
    page = Page((out / "report.html").read_text("utf-8"))
    tables = [t for t in page.tables if t[0][0] == "mode"]
    assert [len(t) - 1 for t in tables] == [3, 2]
    for table, fixed in zip(tables, (False, True)):
        M, K, _ = mck(fixed_base=fixed)
        lam, phi = scipy.linalg.eigh(K, M)
        # shapes scaled to a largest entry of +1, as the README's modal table gives them (the
        # participation factor depends on the scaling, the effective mass does not)
        phi = phi / phi[np.argmax(np.abs(phi), axis=0), range(len(M))]
        r = np.ones(len(M))
        gamma = (phi.T @ M @ r) / np.einsum("ij,jk,ki->i", phi.T, M, phi)
        mass = (phi.T @ M @ r) ** 2 / np.einsum("ij,jk,ki->i", phi.T, M, phi)
        for row, w2, g, m in zip(table[1:], lam, gamma, mass):
            w = math.sqrt(w2)
            assert value(row[1]) == pytest.approx(w, rel=1e-4)
            assert value(row[3]) == pytest.approx(2 * math.pi / w, rel=1e-4)
            assert value(row[5]) == pytest.approx(g, rel=1e-3)
            assert value(row[6]) == pytest.approx(m, rel=1e-4)


def test_the_report_names_the_scenario_and_the_motion(run):
    out, _ = run
    text = (out / "report.html").read_text("utf-8")
    import tomllib
    meta = tomllib.loads(ELCENTRO_SCENARIO.read_text())
    assert f"<title>{meta['scenario']['description']}</title>" in text
    page = Page(text)
    kv = {r[0]: r[1] for t in page.tables for r in t if len(r) == 2}
    assert kv["record"] == "elcentro_1940_ns.csv"
    assert kv["as run"].startswith("PGA 3.4155 m/s²") and "at 2.14 s" in kv["as run"]
    assert value(kv["scale factor"]) == pytest.approx(3.4155 / 3.417, rel=1e-4)
    expect = table_with(page, "")
    assert len(expect) - 1 == len(meta["expect"]) and all(r[0] == "ok" for r in expect[1:])


def test_isofmu_report_makes_it_again_from_the_folder(run, tmp_path, capsys):
    out, _ = run
    copy = tmp_path / "results"
    shutil.copytree(out, copy)
    before = (copy / "report.html").read_bytes()
    (copy / "report.html").unlink()
    assert cli.main(["report", str(copy)]) == 0
    assert (copy / "report.html").read_bytes() == before
    marker = json.loads((copy / ".isofmu-results").read_text())
    assert "report.html" in marker["files"]


def test_isofmu_report_refuses_in_one_line(tmp_path, capsys, run):
    out, _ = run
    cases = []
    cases.append((tmp_path / "missing", "no such folder"))
    (tmp_path / "empty").mkdir()
    cases.append((tmp_path / "empty", "not a readable summary"))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "summary.json").write_text('{"cases": [1, 2]}')
    cases.append((tmp_path / "bad", "not the summary of an isofmu run"))
    theirs = tmp_path / "theirs"
    shutil.copytree(out, theirs)
    (theirs / ".isofmu-results").unlink()  # a folder isofmu does not own
    (theirs / "report.html").write_text("my own report")
    cases.append((theirs, "report.html there was not written by isofmu"))
    for folder, why in cases:
        capsys.readouterr()
        assert cli.main(["report", str(folder)]) == 2, folder
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and why in err and "Traceback" not in err, err
    assert (theirs / "report.html").read_text() == "my own report"


MARKUP = """
[scenario]
name = "markup"
description = "<i>not markup</i> & $x$"
[ground_motion]
record = "records/elcentro_1940_ns.csv"
[simulation]
stop_time = 2.0
[[case]]
name = "<b>bold</b> $1"
[[case]]
name = "fixed & <script>"
fixed_base = true
"""


def test_names_are_shown_as_written(tmp_path, fmu_path):
    """Case names and descriptions with markup or '$' (matplotlib's mathtext) are text in the
    figures and the page, never markup or a failed figure."""
    from helpers import ROOT
    path = tmp_path / "markup.toml"
    path.write_text(MARKUP.replace("records/", (ROOT / "records").as_posix() + "/"))
    out = tmp_path / "out"
    assert isofmu(path, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    text = (out / "report.html").read_text("utf-8")
    page = Page(text)
    assert not any(t in ("i", "script") for t, _ in page.tags)
    assert "&lt;b&gt;bold&lt;/b&gt; $1" in text and "fixed &amp; &lt;script&gt;" in text
    assert "<title>&lt;i&gt;not markup&lt;/i&gt; &amp; $x$</title>" in text
    assert len(list(out.glob("*.svg"))) >= 5


def test_the_engineering_quantities_are_the_references(run, elcentro_scaled):
    """Signed extremes of the storey drift x_s - x_b and of V/W = V / ((m_s + m_e) g) of the
    isolated case, from scipy's response, with their times and the isolated/fixed ratio."""
    out, _ = run
    page = Page((out / "report.html").read_text("utf-8"))
    isolated = next(t for t in page.tables if t[0][:3] == ["quantity", "maximum", "minimum"])
    rows = {r[0].split(" [")[0]: r[1:] for r in isolated[1:]}
    t = elcentro_scaled[0]
    weight = (TABLE_22_2["structure.mass"] + TABLE_22_2["equipment.mass"]) * 9.80665
    refs = {}
    for fixed in (False, True):
        _, o = reference_outputs(elcentro_scaled[1], fixed)
        refs[fixed] = {"Structure drift (relative to the base mat)": o["structure.drift"],
                       "Base shear coefficient V/W": o["structure.base_shear"] / weight}
    for name, series in refs[False].items():
        hi, lo = rows[name][0], rows[name][1]
        assert value(hi) == pytest.approx(series.max(), rel=1e-4), name
        assert value(lo) == pytest.approx(series.min(), rel=1e-4), name
        assert hi.endswith(f"at {t[np.argmax(series)]:.2f} s") and \
            lo.endswith(f"at {t[np.argmin(series)]:.2f} s"), name
        ratio = np.max(np.abs(series)) / np.max(np.abs(refs[True][name]))
        assert value(rows[name][2]) == pytest.approx(ratio, abs=1e-3), name


def test_the_report_names_files_relative_to_the_scenario(run):
    """Issue 20 (18): before, report.html gave the absolute paths of the machine it ran on
    (the scenario file, the record); a report sent to a client names them relative to the
    scenario: the shipped scenario is scenarios/<name>.toml, its record records/<name>.csv."""
    from helpers import ROOT
    out, summary = run
    text = (out / "report.html").read_text("utf-8")
    assert str(ROOT) not in text and ROOT.as_posix() not in text
    assert summary["file"] == str(ELCENTRO_SCENARIO) and ELCENTRO_SCENARIO.is_absolute()
    files = [r[1] for t in Page(text).tables for r in t if len(r) == 2 and r[0] == "file"]
    assert files[0] == "elcentro_isolated_vs_fixed.toml", files
    assert files[1].startswith("../records/elcentro_1940_ns.csv (m/s2, dt 0.02 s"), files
    assert f"({ELCENTRO_SCENARIO.name})</p>" in text
