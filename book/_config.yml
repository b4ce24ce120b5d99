# jupyter-book 1.x configuration. Build from the repository root:
#   jupyter-book build . --config book/_config.yml --toc book/_toc.yml --path-output book -n -W --keep-going
title: "rotref: Lu et al. (2021) reproduced"
author: the rotref project
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [".venv/*", ".cache/*", "_build/*", "book/_build/*", "**.ipynb_checkpoints", ".pytest_cache/*", "README.md"]

execute:
  execute_notebooks: cache
  cache: "book/_build/.jupyter_cache"
  timeout: 300
  allow_errors: false
  stderr_output: show

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_download_button: true
  use_fullscreen_button: false
  home_page_in_navbar: true
  comments:
    hypothesis: false
    utterances: false

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""

latex:
  latex_documents:
    targetname: rotref.tex

bibtex_bibfiles:
  - book/references.bib

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence
    - deflist

sphinx:
  extra_extensions:
    - sphinx-mathjax-offline
  # book/_ext/rotref_links.py: register ids and test names become links, page contents, data copies
  local_extensions:
    rotref_links: _ext
  config:
    html_show_copyright: false
    # the book's own figures and tables are numbered by chapter ("Figure 5.1"); the paper's are
    # always written "paper Fig. N" / "Table N" in the text
    numfig: true
    numfig_secnum_depth: 1
    numfig_format: {figure: "Figure %s", table: "Table %s", code-block: "Listing %s", section: "Section %s"}
    # rotref.tables / book/_ext: table, status and print styles (light and dark), folded-table printing
    html_static_path: ["book/_static"]
    html_css_files: ["rotref.css"]
    html_js_files: ["rotref.js"]
    nb_merge_streams: true
    bibtex_reference_style: author_year
    # Markdown outputs (e.g. the equation records) are parsed as MyST: $...$ math, roles
    nb_render_markdown_format: myst
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_theme_options:
      use_download_button: true
      show_navbar_depth: 1
      navigation_with_keys: false
    # pydata-sphinx-theme writes "" as the mode on a first visit and logs "Got invalid theme mode"
    html_context: {default_mode: auto}
