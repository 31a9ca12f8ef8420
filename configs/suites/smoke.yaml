# A quick end-to-end check: every policy and condition, one seed, short episodes.
name: smoke
description: LS, HS, OS x nominal, disturbed, 1 seed, 5 s episodes, decisions every 10 ticks.
policies:
  - LS
  - HS
  - name: OS
    params:
      solver: exact
conditions: [nominal, disturbed]
seeds: 1
env_kwargs:
  max_episode_seconds: 5.0
  decision_every: 10
figures: true
# Seeds vary the nominal conditions (table height, friction, sensor noise) and, when disturbed,
# the disturbances within the paper's measured spans.
condition_kwargs:
  disturbed:
    params: {randomize_disturbances: true}
workers: 2
