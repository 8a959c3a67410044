"""bedlamcc: a Blender-driven generator of close-range synthetic humans with exact labels."""
__version__ = "0.1.0"
