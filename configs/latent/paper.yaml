# Published FreeMusco / ControlVAE sizes (512-unit networks, 2048 transitions and 8 minibatches
# of 512 per stage each iteration, policy lr 1e-5). Meant for a GPU (--device cuda) or a long run.
base: humanoid.yaml

networks:
  hidden: 512

world_model:
  hidden: 512
  batch: 512
  minibatches: 8

policy:
  lr: !!float 1e-5
  batch: 512
  minibatches: 8

collection:
  steps_per_iteration: 2048
  warmup_steps: 8192
