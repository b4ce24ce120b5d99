format: jb-book
root: notebooks/intro
parts:
  - numbered: true
    caption: The paper and its method
    chapters:
      - file: book/method
      - file: notebooks/equations
  - numbered: true
    caption: Reproduction, stage by stage
    chapters:
      - file: notebooks/inputs
      - file: notebooks/photogrammetry
      - file: notebooks/classical_fit
      - file: notebooks/equal_weight
      - file: notebooks/weighted_iteration
      - file: notebooks/error_comparison
  - numbered: true
    caption: Records
    chapters:
      - file: notebooks/register
      - file: notebooks/record
      - file: notebooks/erratum
  - numbered: true
    caption: Beyond the paper
    chapters:
      - file: notebooks/oracle
      - file: notebooks/specification
      - file: notebooks/peers
      - file: notebooks/monte_carlo
      - file: notebooks/pipeline
  - numbered: true
    caption: Using rotref
    chapters:
      - file: book/reproduce
      - file: book/references
