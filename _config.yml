title: "uamlit: obstacle-aware 4D trajectories for urban air mobility"
author: the uamlit authors
copyright: "2026"
logo: ""
only_build_toc_files: true

# Notebooks arrive executed by papermill (`uamlit book`); Jupyter Book only renders them.
execute:
  execute_notebooks: "off"

exclude_patterns: [".venv/*", "_out/*", "book/_build/*", "data/*", "tests/*", "benchmarks/*", "src/*", "README.md", "**.ipynb_checkpoints", ".pytest_cache/*", ".hypothesis/*"]

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/references.bib

sphinx:
  config:
    bibtex_reference_style: author_year
    html_show_copyright: false
    suppress_warnings: ["mystnb.unknown_mime_type"]
    nb_render_markdown_format: myst

html:
  use_repository_button: false
  home_page_in_navbar: true
