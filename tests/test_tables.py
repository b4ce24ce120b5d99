"""rotref.tables.show_table: captioned, numbered, labelled, no index, no truncation, status as word
and class, per-row precision from the printed text, long tables folded, download link, clear errors."""

import re

import numpy as np
import pandas as pd
import pytest

from rotref.tables import decimals_of, label_for, show_table, variant_columns


def record_like(n=3):
    def cyc(values):
        return [values[i % len(values)] for i in range(n)]
    return pd.DataFrame({
        "table": [14] * n,
        "row": ["loop1"] * n,
        "column": [f"O X (mm) {i}" for i in range(n)],
        "printed": cyc(["123.642", "0.26537", "-7"]),
        "recomputed": cyc([123.6424321, 0.2653712345, -7.04]),
        "abs_diff": cyc([0.0004321, 7.7e-05, 0.04]),
        "status": cyc(["reproduced", "within_rounding", "contradicted"]),
    }, index=range(100, 100 + n))


def cells(markup):
    return [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>.*?</td>", markup, re.S)]


def test_caption_number_anchor_and_no_index():
    t = show_table(record_like(), "Printed beside recomputed", number="5.1")
    local = show_table(record_like(), "c", number=2)
    assert '<span class="rotref-tabnum" data-local="2">Table 2.</span> c' in local.html
    assert '<p class="rotref-table-caption" id="table-5-1-caption">Table 5.1. Printed beside recomputed</p>' in t.html
    assert 'aria-labelledby="table-5-1-caption"' in t.html
    assert 'id="table-5-1"' in t.html
    assert "row_heading" not in t.html and "blank" not in t.html   # no index column
    assert "100" not in "".join(cells(t.html))                        # the index values are gone
    assert repr(t).startswith("Table 5.1. Printed beside recomputed")
    assert t._repr_html_() == t.html


def test_labels_and_units():
    df = pd.DataFrame({"worst_engineering": [1.5], "abs_diff": [0.1], "x": [2.0]})
    t = show_table(df, "c", labels={"x": "Radius"}, units={"x": "mm", "abs_diff": "mm"})
    heads = re.findall(r"<th[^>]*>(.*?)</th>", t.html)
    assert heads == ["Worst engineering", "|Difference| (mm)", "Radius (mm)"]
    assert label_for("snake_case_name") == "Snake case name"


def test_printed_text_kept_and_floats_one_digit_more_than_printed():
    t = show_table(record_like(), "c")
    row = t.frame.iloc[:, 3:6].values.tolist()
    assert row[0] == ["123.642", "123.6424", "0.0004"]   # 3 printed decimals -> 4 shown
    assert row[1] == ["0.26537", "0.265371", "0.000077"]  # 5 -> 6; no 7.7e-05
    assert row[2] == ["-7", "-7.0", "0.0"]         # integer printed -> 1 decimal
    assert 'class="data row0 col3 num"' in t.html     # printed numbers align right, as text
    assert decimals_of("1.50") == 2 and decimals_of("12") == 0 and decimals_of("n/a") is None


def test_precision_int_dict_and_auto():
    df = pd.DataFrame({"a": [1.23456, 2.0], "b": [1234.5678, 1.0], "k": [1, 2]})
    assert show_table(df, "c", precision=2).frame["a"].tolist() == ["1.23", "2.00"]
    t = show_table(df, "c", precision={"a": 1})
    assert t.frame["a"].tolist() == ["1.2", "2.0"] and t.frame["b"].tolist() == ["1235", "1"]
    assert t.frame["k"].tolist() == ["1", "2"]
    auto = show_table(pd.DataFrame({"v": [0.00123456, 0.5]}), "c").frame["v"].tolist()
    assert auto == ["0.0012", "0.5000"]
    nan = show_table(pd.DataFrame({"v": [np.nan, 1.0]}), "c").frame["v"].tolist()
    assert nan[0] == "\u2013"


def test_status_word_and_class_not_inline_colour():
    t = show_table(record_like(), "c")
    assert "within rounding" in cells(t.html)
    assert 'class="rotref-status rotref-status-contradicted' in t.html or \
        "rotref-status rotref-status-contradicted" in t.html
    assert "background" not in t.html and "style=" not in t.html   # colours come from the CSS classes
    assert "<style" not in t.html
    plain = show_table(record_like(), "c", status_column=False)
    assert "rotref-status" not in plain.html and "within_rounding" in cells(plain.html)


def test_cell_status_colours_each_cell():
    values = pd.DataFrame({"left": [1.0, 2.0], "right": [3.0, 4.0]})
    statuses = pd.DataFrame({"left": ["reproduced", "contradicted"], "right": ["not_reproduced", ""]})
    t = show_table(values, "c", cell_status=statuses)
    body = t.html.split("<tbody>", 1)[1]
    # three coloured number cells and, once per row, the statuses in words (the worst status's colour)
    assert body.count("rotref-status ") == 3 + 2
    assert "(contradicted)" not in t.html and "(within rounding)" not in t.html   # no word repeated per cell
    assert t.frame["row status"].tolist() == ["Right: not reproduced; Left: reproduced", "contradicted"]
    assert "rotref-status-not_reproduced\" >Right: not reproduced; Left: reproduced</td>" in t.html


def test_grouped_headers_and_row_status():
    values = pd.DataFrame({"X printed": ["1.0", "2.0"], "X ours": [1.01, 2.02], "X diff": [0.01, 0.02],
                           "Y printed": ["3.0", "4.0"], "Y ours": [3.0, 4.1], "Y diff": [0.0, 0.1]})
    statuses = pd.DataFrame([["reproduced"] * 3 + ["reproduced"] * 3, ["within_rounding"] * 3 + ["not_reproduced"] * 3],
                            columns=values.columns)
    t = show_table(values, "c", cell_status=statuses)
    assert 'colspan="3"' in t.html                 # "X" spans printed, ours, diff
    assert t.frame["row status"].tolist() == ["reproduced", "Y: not reproduced; X: within rounding"]


def test_numbers_at_a_meaningful_precision():
    from rotref.tables import fmt_p, fmt_sci, program_words

    t = show_table(pd.DataFrame({"statistic": [1.15e10, 6.099, 0.1078], "p_value": [0.0, 4.2e-7, 0.9261],
                                 "p_misses": ["<3e-05", "1", "0.5"]}), "c")
    assert t.frame["statistic"].tolist() == ["1.15e+10", "6.10", "0.108"]
    assert t.frame["p_value"].tolist() == ["< 1e-300", "4.20e-07", "0.926"]
    assert t.frame["p_misses"].tolist() == ["< 3e-05", "1", "0.5"]
    assert fmt_p(1e-301) == "< 1e-300" and fmt_p(0.0123456) == "0.0123" and fmt_sci(12345.0) == "1.23e+04"
    mixed = show_table(pd.DataFrame({"v": [88.36487269204981, "text"]}), "c").frame["v"].tolist()
    assert mixed == ["88.36", "text"]
    # numbers written as text get one decimal more than the row's printed number; the printed text stays
    e = show_table(pd.DataFrame({"printed": ["3597.183", "0.5"], "(a) value": ["3597.111374", "0.51234"],
                                 "diff": ["+287.818504", "0.1"]}), "c").frame
    assert e["printed"].tolist() == ["3597.183", "0.5"] and e["(a) value"].tolist() == ["3597.1114", "0.51"]
    assert e["diff"].tolist() == ["+287.8185", "0.1"]
    assert program_words("resection;control=1-4;pp=none;f=table5") == \
        "resection: control points 1-4, principal point none, focal length of Table 5"
    r = show_table(pd.DataFrame({"reading": ["resection;control=1-4;pp=none"]}), "c")
    assert 'title="resection;control=1-4;pp=none"' in r.html and ">resection: control points 1-4, principal point none<" in r.html


def test_no_truncation_of_long_text_or_many_columns():
    long_text = "x" * 500
    df = pd.DataFrame({f"c{i}": [long_text] for i in range(40)})
    t = show_table(df, "wide")
    assert t.html.count(long_text) == 40 and "..." not in t.html and "\u2026" not in t.html
    assert 'class="rotref-table-scroll"' in t.html


def test_long_table_summary_and_all_rows_folded_with_download():
    df = record_like(42)
    t = show_table(df, "All rows", number=3, download="data/reproduction.csv")
    summary, full = t.html.split("<details", 1)
    assert "counts per status of its 42 rows" in summary
    assert "<summary>All 42 rows</summary>" in full
    assert len(re.findall(r"<tr>", full)) == 43            # header + every row
    assert '<a href="../data/reproduction.csv" download>' in t.html
    head = show_table(df, "All rows", summary_rows=5, status_column=False)
    assert "first 5 of 42 rows" in head.html
    short = show_table(record_like(25), "short")
    assert "<details" not in short.html


def test_html_is_escaped():
    t = show_table(pd.DataFrame({"a<b": ["<script>x</script> & y"]}), "caption <i>")
    assert "<script>" not in t.html and "&lt;script&gt;" in t.html and "A&lt;b" in t.html
    assert "caption &lt;i&gt;" in t.html


@pytest.mark.parametrize("kwargs, message", [
    (dict(labels={"nope": "x"}), "labels names columns"),
    (dict(units={"nope": "mm"}), "units names columns"),
    (dict(precision="nope"), "precision names column"),
    (dict(status_column="nope"), "status_column"),
    (dict(cell_status=pd.DataFrame({"a": ["reproduced"] * 2})), "cell_status has shape"),
])
def test_bad_arguments_raise_clear_valueerror(kwargs, message):
    with pytest.raises(ValueError, match=message):
        show_table(pd.DataFrame({"a": [1.0]}), "c", **kwargs)


def test_bad_frame_or_caption():
    with pytest.raises(ValueError, match="DataFrame"):
        show_table([1, 2], "c")
    with pytest.raises(ValueError, match="caption"):
        show_table(pd.DataFrame({"a": [1]}), "  ")
    with pytest.raises(ValueError, match="summary_rows"):
        show_table(record_like(30), "c", summary_rows="x")


def test_variant_columns_split_readings():
    df = pd.DataFrame({"variant": ["plane=svd;through=midpoint", "plane=eq1;bare"], "matched": [4, 3]})
    out = variant_columns(df)
    assert list(out.columns) == ["plane", "through", "variant", "matched"]
    assert out["through"].tolist() == ["midpoint", ""] and out["variant"].tolist() == ["", "bare"]
    with pytest.raises(ValueError, match="not a column"):
        variant_columns(df, "nope")
    pos = variant_columns(pd.DataFrame({"reading": ["squared|svd", "sum|eq1|x"]}), "reading", sep="|",
                          names=["objective", "plane"])
    assert pos.to_dict("list") == {"objective": ["squared", "sum"], "plane": ["svd", "eq1"], "reading": ["", "x"]}


def test_inline_math_in_text_cells_is_typeset_and_short_text_does_not_wrap():
    t = show_table(pd.DataFrame({"name": ["$QO_g$, weights <x>"], "short": ["O X (mm)"]}), "c")
    assert '<span class="math notranslate nohighlight">\\(QO_g\\)</span>, weights &lt;x&gt;' in t.html
    assert t.html.count("txt nw") == 1 and 'col1 txt nw" >O X (mm)' in t.html


def test_book_extension_links_only_register_ids_outside_code_and_links():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "book" / "_ext"))
    import rotref_links

    out = rotref_links.link_html(
        "<p>C05 and X99, <code>C05</code> <a href='x'>C05</a> held by tests/test_a.py::test_b</p>",
        {"C05"}, lambda i: f"register.html#{i}", lambda p: f"../{p}")
    assert out.count('href="register.html#C05"') == 1 and "X99" in out and "<code>C05</code>" in out
    assert '<a class="reference download rotref-test" href="../tests/test_a.py">tests/test_a.py::test_b</a>' in out
    assert rotref_links.number_tables('<span class="rotref-tabnum" data-local="2">Table 2.</span>', "5") == \
        '<span class="rotref-tabnum" data-local="2">Table 5.2.</span>'
