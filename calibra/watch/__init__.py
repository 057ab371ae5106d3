"""calibra watch: a verdict for each episode as a recording saves it (see session.py)."""
