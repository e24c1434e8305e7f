"""agglodem: DEM of adhesive agglomerates impacting a wall."""
__version__ = "0.1.0"
