# The documentation site: `mkdocs build --strict` (CI: scripts/test.sh), `mkdocs serve` to read it.
# Tools: `uv pip install --group docs`. The API reference is read from the source by griffe
# (nothing is imported; the compiled core through its stub grasp6d/_core.pyi).
site_name: grasp6d
site_description: 6-DOF grasp planning by optimising a learned score (Zhou & Hauser), with a Rust core
repo_name: grasp6d
docs_dir: docs
strict: true

nav:
  - Home: index.md
  - Tutorials:
      - tutorials/index.md
      - Planning for your object: tutorials/plan_your_object.md
      - Bringing your own hand: tutorials/your_hand.md
      - A dataset and a model: tutorials/dataset_and_model.md
      - Scaling out with Ray: tutorials/ray.md
      - Training on a GPU: tutorials/gpu.md
  - Architecture: architecture.md
  - The hand format: hands.md
  - The RobotiQ 3-finger hand: robotiq_3f.md
  - Results: results.md
  - Changelog: changelog.md
  - API reference:
      - reference/index.md
      - grasp6d: reference/grasp6d.md
      - grasp6d.objects: reference/objects.md
      - grasp6d.geometry: reference/geometry.md
      - grasp6d.observation: reference/observation.md
      - grasp6d.dataset: reference/dataset.md
      - grasp6d.model: reference/model.md
      - grasp6d.training: reference/training.md
      - grasp6d.planning: reference/planning.md
      - grasp6d.evaluation: reference/evaluation.md
      - grasp6d.viz: reference/viz.md

# every page is in the nav, every link resolves, every anchor exists
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  reference/hooks.py

hooks:
  - docs/reference/hooks.py

theme:
  name: material
  font: false # no Google fonts fetched when the site is viewed: the system's fonts
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
