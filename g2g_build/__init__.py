"""Grid2Guide: compile indoor floor plans into offline kiosk wayfinding sites."""

__version__ = "0.1.0"
