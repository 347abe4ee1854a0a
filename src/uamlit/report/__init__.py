"""Chapter 6 and the files: tables beside the paper's (``tables``), figures (``plots``), maps
(``maps``), a plan's files (``outputs``) and the 4D formats (``exports``)."""
