"""The policy families calibra knows, and the action chunk each predicts per inference.

A chunked policy (ACT, Diffusion Policy, GR00T, pi0) plays a sequence of actions at the recorded
rate, so the clock matters to it; single-step behaviour cloning (``bc``: robomimic's BC, an MLP
from the current observation to one action) maps each observation to one action and never reads
a timestamp.
"""

# Frames predicted per inference: a shorter episode cannot fill one chunk. ACT (Zhao et al. 2023)
# 100; Diffusion Policy (Chi et al. 2023) horizon 16; GR00T N1 and pi0 action horizons 16 and 50;
# single-step BC one.
POLICY_CHUNKS = {"act": 100, "diffusion": 16, "gr00t": 16, "pi0": 50, "bc": 1}
POLICIES = tuple(POLICY_CHUNKS)
POLICY_NAMES = ", ".join(POLICIES[:-1]) + " or " + POLICIES[-1]  # for help text
