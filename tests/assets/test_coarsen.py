"""Occluder collision pieces: merged down to at most 16, covering the fine ones, deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from harness.assets import library
from harness.assets.coarsen import MAX_PIECES, agreement, merge_pieces
from harness.assets.occluders import CATEGORIES, occluder_shape


@pytest.mark.parametrize("category", ["bowl", "basket", "trash_can", "chair"])
def test_merged_pieces_cover_the_fine_ones_with_the_same_bounds(category):
    fine = occluder_shape(category, 0).parts
    coarse = merge_pieces(fine)
    assert len(coarse) <= MAX_PIECES
    assert np.allclose(np.min([p.bounds[0] for p in fine], 0), np.min([p.bounds[0] for p in coarse], 0))
    assert np.allclose(np.max([p.bounds[1] for p in fine], 0), np.max([p.bounds[1] for p in coarse], 0))
    score = agreement(fine, coarse, samples=4000)
    assert 0.3 < score["volume"] <= 1.0 and score["fill_p95"] < 0.1
    # Every fine vertex lies inside some coarse piece (the merge only adds volume).
    inside = np.zeros(sum(len(p.vertices) for p in fine), bool)
    points = np.concatenate([p.vertices for p in fine])
    for piece in coarse:
        from scipy.spatial import ConvexHull

        eq = ConvexHull(piece.vertices).equations
        inside |= np.all(points @ eq[:, :3].T + eq[:, 3] <= 1e-9, axis=1)
    assert inside.all()


def test_merging_is_deterministic_and_leaves_few_pieces_alone():
    fine = occluder_shape("bucket", 3).parts
    a, b = merge_pieces(fine), merge_pieces(fine)
    assert [p.vertices.tobytes() for p in a] == [p.vertices.tobytes() for p in b]
    few = occluder_shape("box", 0).parts
    assert merge_pieces(few) is few


def test_the_library_serves_merged_pieces_from_its_disk_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ENVAWARE_CACHE", str(tmp_path))
    library._COARSE.clear()
    first = library.occluder_shape("pot", 2)
    assert len(first.parts) <= MAX_PIECES < len(library.fine_occluder_shape("pot", 2).parts)
    assert list((tmp_path / "coarse_occluders").glob("pot_2_*.npz"))
    library._COARSE.clear()
    again = library.occluder_shape("pot", 2)  # read back from the file
    assert [p.vertices.tobytes() for p in again.parts] == [p.vertices.tobytes() for p in first.parts]
    assert all(len(library.occluder_shape(c, 0 if CATEGORIES[c].novel else 1).parts) <= MAX_PIECES
               for c in CATEGORIES)  # fmt: skip
