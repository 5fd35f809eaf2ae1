# FetchPush with the HER code's settings at two MPI workers' sample throughput, in one process
# (docs/results/fetchpush_her_recipe_500k): the recipe under which HER learns FetchPush here.
#   gsrl train --env FetchPush --algo her --config examples/configs/fetchpush.yaml
#   gsrl compare --envs FetchPush --algos her,gsrl --config examples/configs/fetchpush.yaml ...
# The paper's F.2/F.3 settings (200-step episodes, 50 updates of batch 256 per episode, Adam
# 5e-4, polyak 0.98 every update, random actions 0.2) are the defaults without this file; with
# them HER stayed at chance on FetchPush for 500k steps (docs/results/fetchpush_her_paper_settings_500k).
train_episode_steps: 50      # the env's own episode length (F.2: 200)
eval_episode_steps: 50       # success at the last of 50 steps (F.2: 500)
gradient_steps: 10           # per 50-step episode (2 workers: 40 updates per 4 episodes) ...
batch_size: 512              # ... each averaging 2 x 256 samples
learning_rate: 0.001         # Adam 1e-3, as the HER code (F.3: 5e-4)
tau: 0.0125                  # (1 - 0.0125)^4 ~ 0.95: the HER code's polyak once per 4 episodes
target_update: phase         # the target networks move once per episode, after its updates
random_action_prob: 0.3      # the HER code's (F.3: 0.2)
eval_freq: 25000
checkpoint_every: 50000
