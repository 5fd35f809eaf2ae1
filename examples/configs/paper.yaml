# The paper as written: its algorithm (Sec. 3, every mechanism beyond the paper off) trained with
# its App. F.2/F.3 settings on whatever env is given.
#   gsrl train --env PointMaze-U-Far --config examples/configs/paper.yaml
#   gsrl compare --envs FetchPush --algos her,gsrl --config examples/configs/paper.yaml ...
# Without this file an env trains with its own recipe (`gsrl envs ENV` shows both recipes).
recipe: paper
gsrl:
  method: paper
