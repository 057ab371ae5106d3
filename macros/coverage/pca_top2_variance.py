"""pca_top2_variance: Share of the episode's standardised action variance in two principal components."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames


@metric(
    name="pca_top2_variance",
    version=1,
    analyzer="coverage",
    unit="fraction of variance",
    better="none",
    needs=("action",),
    negligible=0.05,
    description="Share of the episode's (standardised) action variance in its first two principal components.",
    citation="principal component analysis (Pearson 1901; Jolliffe 2002)",
)
def pca_top2_variance(f: Frames) -> np.ndarray:
    x, seg, n = f.action, f.seg, f.n
    if not np.isfinite(x).all():  # the usual chunk has no NaN: no rows to drop
        finite_rows = np.all(np.isfinite(x), axis=1)
        x, seg = sg.rows(x, finite_rows), seg[finite_rows]
    c = sg.counts(seg, n)
    mean = sg.mean(x, seg, n)
    centred = x - sg.per_row(mean, seg)
    std = np.sqrt(sg.mean(centred**2, seg, n))  # population std
    live = std > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        z = centred
        z /= sg.per_row(std, seg)
    if not live.all():
        z[~sg.per_row(live, seg)] = 0.0  # a dimension that never moves in its episode adds nothing
    cov = sg.gram(z, seg, n)  # every episode's z^T z (its covariance times its frames)
    eigen = np.sort(np.linalg.eigvalsh(cov), axis=1)[:, ::-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = eigen[:, :2].sum(axis=1) / eigen.sum(axis=1)
    k = live.sum(axis=1)
    out[k <= 2] = 1.0
    out[(c < 3) | (k == 0)] = np.nan
    return out


def compute_pca_top2_variance(x) -> float:
    """Share of the episode's variance (dimensions standardised) in its first two principal
    components: near 1 for a motion confined to a plane of joint space."""
    return float(pca_top2_variance(Frames.one(action=x))[0])
