"""The house of the code (tools/house.py): no import circles between the Python modules, nor
between their packages, nor between the C sources (an #include circle), and no benchmark inside
the package (benchmarks live in bench/, outside what is installed)."""

import sys

from helpers import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import house  # noqa: E402


def test_no_import_circle_between_python_modules_or_packages():
    arrows = house.python_arrows(house.python_modules())
    assert house.circles(arrows) == []
    assert house.circles(house.packages(arrows)) == []
    # a lazy import inside a function is an arrow too: the walk must see one
    assert "isofmu.studies.driver" in arrows["isofmu.cli"]


def test_no_include_circle_between_c_sources():
    rooms = house.c_rooms()
    assert len(rooms) >= 3 and house.circles(rooms) == []


def test_the_fmi_standard_header_is_not_the_structure_face_room():
    """fmi2_common.c (the plumbing both native faces share) includes the standard's
    fmi2Functions.h and the faces include fmi2_common.h: before, the standard header counted as
    the room fmi2Functions (the structure's face) and made a circle that is not there."""
    rooms = house.c_rooms()
    assert rooms["fmi2_common"] == {"messages"}
    assert {"fmi2_common", "model", "messages"} <= rooms["fmi2Functions"]
    assert {"fmi2_common", "messages", "sampler"} <= rooms["source"]


def test_a_circle_is_found_where_there_is_one():
    assert house.circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert house.floors({"a": set(), "b": {"a"}, "c": {"b", "a"}}) == {"a": 0, "b": 1, "c": 2}


def test_no_benchmark_inside_the_package():
    assert not [m for m in house.python_modules() if "bench" in m.rsplit(".", 1)[-1]]


def test_a_law_without_its_c_entry_stops_the_build(monkeypatch):
    """A law registered in fmu_src/laws.py but missing from laws.c's table would reach the C
    steppers without functions: the build says which entry to add."""
    import pytest
    from isofmu.fmu import laws
    from isofmu.packaging import build

    class Spring(laws.Linear):
        code, key, name = 6, "spring", "spring"
    monkeypatch.setitem(laws.LAWS, 6, Spring())
    with pytest.raises(SystemExit, match=r"laws.c: no entry for bearing law 6 \(spring\).*"
                                         r"\[LAW_SPRING\]"):
        build._read_native(("laws.c",))
