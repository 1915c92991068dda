# The 15-minute run: SAC + Bayes + HER on FetchPush, 3000 episodes, on 2 cores. As
# learning_ebp.yaml (EBP 0.8, gamma 0.95, SAC with 30 % uniform random actions) with 0.4 updates per
# env step, as baselines' single-worker HER (40 batches per 2 x 50 steps).
include: learning_ebp.yaml
task: FetchPush
algorithm: sac
bayes: true
updates_per_step: 0.4
# The lockstep Bayes service (the default): 13.5 minutes, and the run is a function of its seed
# (docs/performance.md; the asynchronous one took 13.7).
