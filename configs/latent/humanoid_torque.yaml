# humanoid, torque-actuated twin (FreeMusco/HumanoidTorque-v0): the humanoid recipe unchanged, on one
# motor per joint DoF with the muscle-derived torque limits. The env has no activation states, so
# world_model.activation has nothing to model (either setting gives the same network).
# Hand-tuned variant: --set env.kwargs.torque_scale=0.5 (every limit halved, to human joint maxima).
base: humanoid.yaml

env:
  id: FreeMusco/HumanoidTorque-v0
  character: humanoid
  kwargs:
    torque_scale: 1.0        # x the muscle-derived limits (freemusco_envs.characters.torque_limits)
