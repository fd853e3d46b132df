site_name: wisar_env
site_description: PettingZoo multi-robot wilderness search and rescue with isoprobability-curve target-motion prediction
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Using it: using.md
  - Environment: env.md
  - Prediction model: model.md
  - Results: results.md
  - Real terrain: real_terrain.md
  - Robustness: robustness.md
  - Real lost people: real_cases.md
  - Leaderboard: leaderboard.md
  - Learned teams: learned_teams.md
  - Training: training.md
  - Watching a search: replay.md
  - Examples: examples.md
  - Scaling out on Ray: scaling.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Extending it: extending.md
  - Testing: testing.md
  - Reliability: reliability.md
  - Mutation report: mutation_report.md
  - Releasing: releasing.md
  - API:
      - Public names: api.md
      - wisar_env: reference/wisar_env.md
      - Terrain and prediction: reference/model.md
      - Rendering: reference/render.md
      - Baselines and evaluator: reference/baselines.md
      - Training: reference/training.md
  - References: references.md
  - Changelog: changelog.md
exclude_docs: |
  make_figures.py
  make_real_terrain.py
  package_graph.py
  cpu_paths.py
validation:
  # a link to a file that is not a page fails `mkdocs build --strict` (name repository files
  # as code spans, `training/teacher.py`; tests/test_docs.py checks those paths exist)
  links:
    not_found: warn
    unrecognized_links: info
    anchors: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            docstring_options:
              # the code documents several parameters in one entry ("shape, cell_size_m: ...")
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
