# The paper's comparison (Sec. IV): LS, HS and OS, nominal and disturbed, 3 seeds.
# Fields: see vicbench.benchmark.SuiteConfig (unknown keys are rejected).
name: default
description: LS vs HS vs OS on the table-cleaning task, nominal and disturbed (paper Figs. 5 and 6).
policies:
  - LS
  - HS
  - name: OS
    params:
      solver: exact
conditions: [nominal, disturbed]
seeds: 3
env_kwargs: {}
figures: true
# Seeds vary the nominal conditions (table height, friction, sensor noise) and, when disturbed,
# the disturbances within the paper's measured spans.
condition_kwargs:
  disturbed:
    params: {randomize_disturbances: true}
workers: 2
