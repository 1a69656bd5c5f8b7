site_name: Vantage
site_description: Where to put the camera for each demonstration, for viewpoint-robust visuomotor policies
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
hooks:
  - docs/hooks/results_tables.py   # results tables made from benchmarks/results/ at build time

nav:
  - Home: index.md
  - Getting started:
      - Install and the two commands: install.md
      - The vantage command: cli.md
  - Topics:
      - Viewpoints: viewpoints.md
      - Data: data.md
      - Policies and training: policies.md
      - Fine-tuning: finetuning.md
      - Evaluation: evaluation.md
      - Studies (vantage run): studies.md
      - Optimizer: optimizer.md
      - Real robots: real-robots.md
  - Results: results.md
  - Benchmarks:
      - How they are measured: benchmarks/index.md
      - Rendering and data: benchmarks/rendering-and-data.md
      - Optimizer: benchmarks/optimizer.md
      - Policies: benchmarks/policies.md
      - Fine-tuning: benchmarks/fine-tuning.md
      - Evaluation: benchmarks/evaluation.md
      - Tasks: benchmarks/tasks.md
  - The project: project.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
