format: jb-book
root: book/intro
chapters:
  - file: book/notation
  - file: book/lemmas
  - file: notebooks/p1_impedance_four_link
  - file: notebooks/p2_adaptive_two_link
  - file: notebooks/p3_adaptive_pd_damping
  - file: notebooks/p4_pendulum_projection
  - file: book/references
