# The docs site: `make docs` serves it, `make test` builds it with --strict (a broken link,
# anchor or a page left out of the nav fails). docs/reference/ is written by
# scripts/gen_docs.py from the code (`make docs-gen`).
site_name: synergy
site_description: Motor-synergy generalisation (Kutsuzawa & Hayashibe 2022) as a job service
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.suggest
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Tutorials:
      - tutorials/index.md
      - Reproduce the paper from the shipped policies: tutorials/reproduce.md
      - Train and combine your own pair: tutorials/train_and_combine.md
      - The same over HTTP: tutorials/http.md
      - The same from Python: client.md
  - How-to guides:
      - how-to/index.md
      - Reach your own targets: how-to/own_targets.md
      - Choose a pair on held-out planes: how-to/select.md
      - Bring your own body: how-to/own_body.md
      - Run a cluster with several workers: how-to/cluster.md
      - Resume after a crash: how-to/resume.md
      - API keys and scopes: how-to/api_keys.md
      - Choose presets: how-to/presets.md
      - Export results and figures: how-to/export.md
      - Operate the service: service.md
  - Reference:
      - reference/index.md
      - Command line: reference/cli.md
      - HTTP API: reference/http.md
      - Python client: reference/client.md
      - Parameter models: reference/parameters.md
      - Configuration: reference/configuration.md
      - Job kinds: reference/kinds.md
  - Explanation:
      - explanation/index.md
      - The method: explanation/method.md
      - The reproduction: reproduction.md
      - The hand reading: hand_reading.md
      - Training and selection: training.md
      - Other bodies: bodies.md
      - Performance: performance.md
      - Reliability: reliability.md
      - Architecture: architecture.md
