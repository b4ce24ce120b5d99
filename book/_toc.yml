format: jb-book
root: notebooks/intro
parts:
  - caption: The paper and its method
    chapters:
      - file: book/method
      - file: notebooks/equations
  - caption: Reproduction, stage by stage
    chapters:
      - file: notebooks/inputs
      - file: notebooks/photogrammetry
      - file: notebooks/classical_fit
      - file: notebooks/equal_weight
      - file: notebooks/weighted_iteration
      - file: notebooks/error_comparison
  - caption: Records
    chapters:
      - file: notebooks/register
      - file: notebooks/record
      - file: notebooks/erratum
  - caption: Beyond the paper
    chapters:
      - file: notebooks/oracle
      - file: notebooks/specification
      - file: notebooks/peers
      - file: notebooks/monte_carlo
  - caption: Using rotref
    chapters:
      - file: book/reproduce
