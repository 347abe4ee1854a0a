"""Sparse helpers of the conic programs: all region half-spaces stacked (:class:`_Stacked`), selectors,
and the scaled frame's length unit :data:`_UNIT_M`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from uamlit.decomposition.regions import Region

__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class _Stacked:
    """All region half-spaces stacked: rows ``offset[i]:offset[i+1]`` of ``A``, ``b`` are region i."""

    A: NDArray[np.float64]
    b: NDArray[np.float64]
    offset: NDArray[np.int64]

    @classmethod
    def of(cls, regions: Sequence[Region], origin: NDArray[np.float64], unit_m: float) -> "_Stacked":
        """Half-spaces in the scaled frame ``x' = (x - origin) / unit_m``: ``A x' <= (b - A origin) / unit_m``."""
        counts = np.array([len(r.b) for r in regions], dtype=np.int64)
        offset = np.concatenate([[0], np.cumsum(counts)])
        A = np.vstack([r.A for r in regions]) if regions else np.zeros((0, 2))
        b = np.concatenate([r.b for r in regions]) if regions else np.zeros(0)
        # element-wise, not a BLAS product: the same bits on every machine (uamlit.margins)
        return cls(A, (b - A[:, 0] * origin[0] - A[:, 1] * origin[1]) / unit_m, offset)

    def membership(self, region_of: NDArray[np.int64], n_cols: int, col_of: NDArray[np.int64]
                   ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Sparse ``M`` (R, 2 n_cols) and ``B`` (R, n_cols) such that ``M z <= B y`` says
        ``A_{region_of[k]} z[col_of[k]] <= b_{region_of[k]} y[col_of[k]]`` for every k; points are
        flattened as ``z[2c], z[2c + 1]``."""
        counts = self.offset[region_of + 1] - self.offset[region_of]
        rows_total = int(counts.sum())
        owner = np.repeat(np.arange(len(region_of)), counts)
        local = np.arange(rows_total) - np.repeat(np.cumsum(counts) - counts, counts)
        src_rows = self.offset[region_of][owner] + local
        cols = col_of[owner]
        r = np.arange(rows_total)
        M = sp.csr_matrix(
            (np.concatenate([self.A[src_rows, 0], self.A[src_rows, 1]]),
             (np.concatenate([r, r]), np.concatenate([2 * cols, 2 * cols + 1]))),
            shape=(rows_total, 2 * n_cols))
        B = sp.csr_matrix((self.b[src_rows], (r, cols)), shape=(rows_total, n_cols))
        return M, B


#: Length unit of the conic programs, m. Coordinates are shifted to the start-goal midpoint and divided
#: by this, and times are measured in units of ``_UNIT_M / V`` (so the airspeed is 1): EPSG:32118
#: coordinates (~3e5 m) used as they are make Clarabel's problems badly scaled.
_UNIT_M = 1000.0


def _selector(idx: NDArray[np.int64], n_cols: int) -> sp.csr_matrix:
    """Sparse (len(idx), n_cols) picking entries ``idx``."""
    k = len(idx)
    return sp.csr_matrix((np.ones(k), (np.arange(k), idx)), shape=(k, n_cols))


def _point_selector(idx: NDArray[np.int64], n_cols: int) -> sp.csr_matrix:
    """Sparse (2 len(idx), 2 n_cols) picking flattened points ``idx``."""
    return sp.kron(_selector(idx, n_cols), sp.identity(2), format="csr")
