"""Chapter 1, the data: coordinates and frames (``geo``), the building file and its download
(``buildings``, ``download``), scenarios and named places (``scenarios``, ``places``), the obstacles at a
cruise altitude (``obstacles``), the wind and its altitude profiles (``wind``, ``wind_profile``) and the
free-space checks (``freespace``). The public API is these modules; names are imported from them."""

__all__ = ["geo", "buildings", "download", "scenarios", "places", "obstacles", "wind", "wind_profile", "freespace",
           "vertiports"]
