"""Chapter 1, the data: coordinates and frames (``geo``), the building file and its download
(``buildings``, ``download``), scenarios and named places (``scenarios``, ``places``), the obstacles at a
cruise altitude (``obstacles``), the wind (``wind``) and the free-space checks (``freespace``)."""
