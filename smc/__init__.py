"""Sliding-mode trajectory tracking (SM-TT) of a differential-drive wheelchair."""
