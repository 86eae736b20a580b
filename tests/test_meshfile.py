"""Tests of proxygrid.io._meshfile: tokens, numbers in one pass, corner splitting, triangulation, exact text."""

import numpy as np
import pytest

from proxygrid.io._meshfile import NotANumber, numbers, split_corners, text_rows, tokenize, triangulate


def test_tokens_and_their_lines():
    tok = tokenize(b"v 1 2\n\n  f\t3/4 \r\nlast")
    assert [tok.text(i) for i in range(len(tok.start))] == ["v", "1", "2", "f", "3/4", "last"]
    np.testing.assert_array_equal(tok.line, [0, 0, 0, 2, 2, 3])
    assert tok.line_text(2) == "f\t3/4"
    assert len(tokenize(b"").start) == 0 and len(tokenize(b" \n ").start) == 0


def test_numbers_in_one_pass_and_the_first_that_is_not_one():
    tok = tokenize(b"1 -2.5e3 nan\ninf 0x1 7")
    np.testing.assert_array_equal(numbers(tok.buf, tok.start[:4], tok.end[:4])[:2], [1.0, -2500.0])
    with pytest.raises(NotANumber) as info:
        numbers(tok.buf, tok.start, tok.end)
    assert info.value.index == 4  # '0x1'
    with pytest.raises(NotANumber) as info:
        numbers(tok.buf, tok.start[:2], tok.end[:2], np.int64)
    assert info.value.index == 1  # '-2.5e3' is no integer
    assert numbers(tok.buf, tok.start[:0], tok.end[:0]).shape == (0,)


def test_split_corners_numbers_as_trimesh_unmerge_faces():
    v = np.array([2, 0, 2, 1, 0])
    uv = np.array([5, 3, 6, 3, 3])
    corner_vertex, (pick_v, pick_uv) = split_corners(v, uv)
    # distinct (v, uv): (0, 3), (1, 3), (2, 5), (2, 6), ordered by position
    np.testing.assert_array_equal(pick_v, [0, 1, 2, 2])
    np.testing.assert_array_equal(pick_uv, [3, 3, 5, 6])
    np.testing.assert_array_equal(corner_vertex, [2, 0, 3, 1, 0])
    # one column: the used positions in their order
    corner_vertex, (pick,) = split_corners(np.array([7, 3, 7, 5]))
    np.testing.assert_array_equal(pick, [3, 5, 7])
    np.testing.assert_array_equal(corner_vertex, [2, 0, 2, 1])


def test_triangulate_face_by_face_or_by_kind():
    corners = np.arange(16)
    sizes = np.array([4, 3, 5, 4])
    np.testing.assert_array_equal(triangulate(corners, sizes, by_kind=False), [
        [0, 1, 2], [2, 3, 0], [4, 5, 6], [7, 8, 9], [7, 9, 10], [7, 10, 11], [12, 13, 14], [14, 15, 12]])
    np.testing.assert_array_equal(triangulate(corners, sizes, by_kind=True), [
        [4, 5, 6], [0, 1, 2], [12, 13, 14], [2, 3, 0], [14, 15, 12], [7, 8, 9], [7, 9, 10], [7, 10, 11]])
    assert triangulate(np.arange(2), np.array([2]), by_kind=True).shape == (0, 3)


def test_text_rows_are_exact():
    values = np.array([[0.1, 1 / 3], [1e-310, -0.0]])
    text = text_rows("vt ", values)
    assert text == "vt 0.1 0.3333333333333333\nvt 1e-310 -0.0\n"
    np.testing.assert_array_equal(np.fromstring(text.replace("vt", ""), sep=" ").reshape(2, 2), values)
    assert text_rows("3 ", np.array([[0, 1, 2]]), "%d") == "3 0 1 2\n" and text_rows("v ", np.zeros((0, 3))) == ""
