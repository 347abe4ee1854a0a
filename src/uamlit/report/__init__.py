"""Chapter 6 and the files: tables beside the paper's (``tables``), figures (``plots``), maps
(``maps``), a plan's files (``outputs``) and the 4D formats (``exports``). The public API is these modules;
names are imported from them."""

__all__ = ["tables", "plots", "maps", "outputs", "exports"]
