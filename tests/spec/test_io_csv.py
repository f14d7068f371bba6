"""Tests of drake_masonry.spec.io.read_csv, the one CSV reader of every CSV input.

Units: sizes in bytes; the measured brick sizes in millimetres.
"""

import pytest

import drake_masonry.spec.io as mut
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.tolerance import read_measured_sizes


def write(tmp_path, data, name="in.csv"):
    p = tmp_path / name
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    return p


def test_rows_by_name_with_lines_bom_crlf_and_extra_columns(tmp_path):
    text = '\ufeff b , a ,note\r\n2,1,x\r\n\r\n"4",3\r\n"multi\nline",5,\r\n6,7,,\r\n'
    dut = mut.read_csv(write(tmp_path, text), ("a", "b"))
    assert [r.line for r in dut] == [2, 4, 5, 7]
    assert [r.cells for r in dut] == [{"b": "2", "a": "1", "note": "x"},
                                      {"b": "4", "a": "3", "note": ""},
                                      {"b": "multi\nline", "a": "5", "note": ""},
                                      {"b": "6", "a": "7", "note": ""}]
    assert dut[0].number("a") == 1.0 and dut[1].optional_number("note") is None
    assert dut[0].source == str(tmp_path / "in.csv")


@pytest.mark.parametrize("data, match", [
    ("", r"in.csv: empty file, expected a header row with a, b"),
    ("\n \n", r"in.csv: empty file"),
    ("a,b\n", r"in.csv: no widgets after the header"),
    ("a\n1\n", r"in.csv: missing column 'b' \(the header needs a, b\)"),
    ("c\n1\n", r"in.csv: missing columns 'a', 'b' \(the header needs a, b\)"),
    ("a,b,a\n1,2,3\n", r"in.csv: column 'a' appears more than once"),
    ("a,b\n1,2\n1,2,3\n", r"in.csv:3: 3 cells, the header has 2 columns"),
    ('a,b\n1,2\n"3,4\n', r"in.csv:3: malformed CSV \(unexpected end of data\)"),
    ('a,b\n"1"x,2\n', r"in.csv:2: malformed CSV"),
    (b"a,b\n1,2\n3,\xe9\n", r"in.csv:3: not UTF-8 text \(byte 0xe9\); save the file as UTF-8"),
    ("a,b\n1,2\n".encode("utf-16"), r"in.csv:1: not UTF-8 text \(byte 0xff\)"),
])
def test_file_errors_name_the_file_and_line(tmp_path, data, match):
    with pytest.raises(InputError, match=match):
        mut.read_csv(write(tmp_path, data), ("a", "b"), rows_called="widgets")


def test_missing_folder_and_too_large(tmp_path):
    with pytest.raises(InputError, match=r"nope.csv: file not found"):
        mut.read_csv(tmp_path / "nope.csv", ("a",))
    with pytest.raises(InputError, match=r": is a folder, expected a file"):
        mut.read_csv(tmp_path, ("a",))
    p = write(tmp_path, "a\n" + "1\n" * 600)
    with pytest.raises(InputError, match=r"in.csv: 1202 bytes, larger than the 1000-byte limit"):
        mut.read_csv(p, ("a",), max_bytes=1000)
    assert len(mut.read_csv(p, ("a",), max_bytes=1202)) == 600  # exactly at the cap: read


@pytest.mark.parametrize("cell, match", [
    ("", r"in.csv:2: column 'a': empty, expected a number"),
    ("abc", r"in.csv:2: column 'a': not a number 'abc'"),
    ("inf", r"in.csv:2: column 'a': must be finite, got inf"),
    ("nan", r"in.csv:2: column 'a': must be finite, got nan"),
])
def test_number_errors_name_line_and_column(tmp_path, cell, match):
    (row,) = mut.read_csv(write(tmp_path, f"a,b\n{cell},1\n"), ("a", "b"))
    with pytest.raises(InputError, match=match):
        row.number("a")
    if cell:
        with pytest.raises(InputError, match=match):
            row.optional_number("a")
    else:
        assert row.optional_number("a") is None


def test_measured_brick_sizes_use_the_reader(tmp_path):
    p = write(tmp_path, "\ufeffheight,length,width\n57.3,195.1,92.4\n", "sizes.csv")
    assert read_measured_sizes(p) == [[195.1, 92.4, 57.3]]
    with pytest.raises(InputError, match=r"sizes.csv:3: column 'width': must be > 0 \[mm\], got 0"):
        read_measured_sizes(write(tmp_path, "length,width,height\n1,2,3\n1,0,3\n", "sizes.csv"))
    with pytest.raises(InputError, match=r"sizes.csv:2: column 'height': not a number 'x'"):
        read_measured_sizes(write(tmp_path, "length,width,height\n1,2,x\n", "sizes.csv"))
    with pytest.raises(InputError, match=r"sizes.csv: missing column 'height'"):
        read_measured_sizes(write(tmp_path, "length,width\n1,2\n", "sizes.csv"))
    with pytest.raises(InputError, match=r"sizes.csv: no measured bricks after the header"):
        read_measured_sizes(write(tmp_path, "length,width,height\n", "sizes.csv"))
