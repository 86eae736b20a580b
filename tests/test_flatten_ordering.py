"""The nested-dissection order of the flattening's large systems (proxygrid/pipeline/flatten/ordering.py,
issue 16): a permutation, less fill than COLAMD on a mesh's pattern, and the same map."""

import importlib

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from proxygrid.pipeline.flatten.ordering import nested_dissection

lscm_mod = importlib.import_module("proxygrid.pipeline.flatten.lscm")


def _wavy(n):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), 0.1 * np.sin(4 * x.ravel()) * np.cos(3 * y.ravel())])
    i = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)[None, :]).ravel()
    f = np.concatenate([np.column_stack([i, i + n, i + 1]), np.column_stack([i + 1, i + n, i + n + 1])])
    return v, f


def _laplacian(f, k):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    a = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(k, k)).tocsr()
    a = ((a + a.T) > 0).astype(float)
    return (sp.diags(np.asarray(a.sum(axis=1)).ravel() + 1e-3) - a).tocsc()


def test_the_order_is_a_permutation_and_fills_less_than_colamd():
    v, f = _wavy(90)
    lap = _laplacian(f, len(v))
    perm = nested_dissection(v, lap)
    assert np.array_equal(np.sort(perm), np.arange(len(v)))
    nd = splu(lap[perm][:, perm].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    colamd = splu(lap, permc_spec="COLAMD", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    fill_nd, fill_colamd = nd.L.nnz + nd.U.nnz, colamd.L.nnz + colamd.U.nnz
    assert fill_nd < 0.9 * fill_colamd, (fill_nd, fill_colamd)
    b = np.random.default_rng(0).normal(size=len(v))
    x = np.empty_like(b)
    x[perm] = nd.solve(b[perm])
    assert np.abs(x - colamd.solve(b)).max() < 1e-9 * np.abs(x).max()


def test_a_large_patch_maps_the_same_in_either_order(monkeypatch):
    v, f = _wavy(80)  # 6,400 vertices: past ND_MIN
    assert len(v) - 2 >= lscm_mod.ND_MIN
    nd = lscm_mod.lscm(v, f)
    monkeypatch.setattr(lscm_mod, "ND_MIN", 10**9)
    colamd = lscm_mod.lscm(v, f)
    assert np.abs(nd - colamd).max() < 1e-9 * np.abs(colamd).max()
