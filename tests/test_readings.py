"""The reading registry: one type for every named interpretation, its spaces and their names."""

import pytest

from rotref import readings
from rotref.readings import FOCAL, INTERSECTION, RECORD, RESECTION, Reading, record_order


def test_names_round_trip_and_follow_the_space_order():
    for space in (RESECTION, INTERSECTION, RECORD, FOCAL):
        rs = space.readings()
        assert len(rs) == len(space) == len({r.name for r in rs})
        assert all(space.parse(r.name) == r for r in rs)
    assert len(RESECTION) == 144 and len(INTERSECTION) == 18
    assert RESECTION.readings()[0].name == "control=1-4;pp=minus;dist=none;axes=as_printed;f=table5;branch=front"
    assert [r.name for r in RECORD.readings()] == ["common", "stated", "fitted"]


def test_labels_outside_the_search_and_bad_readings():
    r = RESECTION.reading(f="fitted")
    assert r["f"] == "fitted" and r not in RESECTION.readings()
    with pytest.raises(ValueError, match="pp must be one of"):
        RESECTION.reading(pp="sideways")
    with pytest.raises(ValueError, match="no option"):
        INTERSECTION.reading(control="1-4")
    with pytest.raises(ValueError, match="exactly the options"):
        INTERSECTION.parse("pp=minus")
    with pytest.raises(ValueError, match="reading must be one of"):
        record_order("guessed")


def test_choice_and_description():
    r = INTERSECTION.reading().choose("best score")
    assert isinstance(r, Reading) and r.chosen and r.why == "best score" and r.space == "intersection"
    assert FOCAL.describe("fitted") == "f fitted (Tables 8, 11)" and RECORD.describe("common")
    assert [record_order(x) for x in ("common", "stated", "fitted")] == [0, 1, 2]
    assert set(readings.SPACES) == {"resection", "intersection", "reading"}
