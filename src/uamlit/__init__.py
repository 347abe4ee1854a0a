"""uamlit: obstacle-aware 4D trajectory design for eVTOL air taxis (GCS-OCP)."""

__version__ = "0.1.0"
