"""How much a claim is believed, from how many reference profiles support it: one table, read by
the claim registry (``calibra claims``) and by the catalog's ``claims`` view alike."""

# (lowest number of supporting reference profiles, label), strongest first.
CONFIDENCE = ((5, "STRONG"), (3, "HIGH"), (2, "MEDIUM"), (1, "LOW"), (0, "NOT VALIDATED"))


def label(supporting: int) -> str:
    return next(name for low, name in CONFIDENCE if supporting >= low)
