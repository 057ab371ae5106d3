"""contact_density: Frames where the state trails the command unusually far: a proxy for contact."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.segments import MAD_TO_SIGMA

CONTACT_SIGMA = 3.0


@metric(
    name="contact_density",
    version=1,
    analyzer="task_structure",
    unit="fraction of frames",
    better="none",
    needs=("action", "state"),
    negligible=0.02,
    description=("Fraction of frames whose tracking error |a - s| exceeds median + 3 * 1.4826 * MAD of the episode's "
                 "errors: the arm held back by something, a proxy for contact without force sensing. NULL when widths "
                 "differ."),
    citation=("contact detection from position tracking error (momentum-observer-free residual, cf. Haddadin et al. "
              "2017, IEEE T-RO 33(6))"),
)
def contact_density(f: Frames) -> np.ndarray:
    a, s, seg, n = f.action, f.state, f.seg, f.n
    if a.shape != s.shape:
        return f.nan()
    error = sg.row_norm(a - s)
    med = sg.median(error, seg, n)
    mad = sg.median(np.abs(error - med[seg]), seg, n)
    out = sg.mean((error > (med + CONTACT_SIGMA * MAD_TO_SIGMA * mad)[seg]).astype(float), seg, n)
    out[sg.counts(seg, n) < 3] = np.nan
    return out


def compute_contact_density(action, state) -> float:
    """Fraction of frames where the state trails the command unusually far: the tracking error
    |a - s| exceeds median + 3 * 1.4826 * MAD of the episode's errors, as when the arm pushes
    against an object or grips it. A proxy for contact where no force sensor is recorded; NaN
    when action and state differ in width."""
    return float(contact_density(Frames.one(action=action, state=state))[0])
