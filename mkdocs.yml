# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build
# --strict`, as .ci/run does: a broken link, anchor or API reference fails the build).
site_name: arlkit
site_description: Planning for Active Reinforcement Learning (BAMCP, BAMCP++, First-N, MCCH)
docs_dir: docs
site_dir: site
# The start page is README.md itself (scripts/mkdocs_hooks.py adds it as index.md), and the
# kernel reference is rendered from arlkit.search (scripts/kernel_reference.py).
hooks:
  - scripts/mkdocs_hooks.py
watch:  # mkdocs serve rebuilds when these change too
  - README.md
  - arlkit
  - plugins
  - scripts
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
# docs/results/ holds the records the results pages are computed from: the reports and
# figures are published with the site, the raw records are not (the pages name their paths).
exclude_docs: |
  results/**/*.jsonl
  results/**/*.json
  results/**/NOTE.md
validation:
  omitted_files: info
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - attr_list
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 2
nav:
  - Start: index.md
  - Running:
      - Running one agent: running.md
      - The researcher's workflow: workflow.md
      - Environments, problem files, specs: foundation.md
      - Model-free agents: modelfree.md
      - Gymnasium: gym.md
  - Planners:
      - BAMCP and BAMCP++: planners.md
      - The exact Bayes-optimal policy: exact.md
      - Planner quality: quality.md
      - Speed: speed.md
  - Writing a plugin: plugins.md
  - Viewer: viewer.md
  - Experiments & the paper:
      - Experiments: experiments.md
      - Reproducing the paper: paper.md
      - Beyond Bernoulli: beyond-bernoulli.md
  - Results: results/index.md
  - API reference:
      - The Python API: api/index.md
      - Registry and plugins: api/registry.md
      - Problems, agents, beliefs: api/problem.md
      - Planners and parts: api/planners.md
      - Search tree and parts: api/search.md
      - Part kernels: api/kernels.md
      - Experiments and the exact solver: api/experiments.md
      - Gymnasium: api/gym.md
  - Development:
      - Layout, tests and CI: development.md
      - Guarantees: guarantees.md
