"""Task specs of the case studies, bundled with robconf (read with importlib.resources)."""
