"""Guidance, one object per firing phase behind one interface (see base.py)."""
