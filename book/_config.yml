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
  use_download_button: false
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

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence
    - deflist

sphinx:
  extra_extensions:
    - sphinx-mathjax-offline
  config:
    html_show_copyright: false
    # rotref.tables / book/_ext: table, status and print styles (light and dark), folded-table printing
    html_static_path: ["book/_static"]
    html_css_files: ["rotref.css"]
    html_js_files: ["rotref.js"]
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_theme_options:
      use_download_button: false
      show_navbar_depth: 1
      navigation_with_keys: false
