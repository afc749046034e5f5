"""Figures. matplotlib is imported lazily inside each function; each returns ``(fig, axes)`` and never shows."""
