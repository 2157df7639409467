# Two target postures drawn as configs/latent/humanoid_scratch.yaml's collection draws them (the rest pose plus
# N(0, 0.4) on every hip / knee / ankle / elbow joint, clipped to the goal range; numpy seed 0), for
# posture_model_check --postures / evaluate --postures: the kind of posture the training asks (training log 33a).
humanoid:
  noise_0: {ankle_inv_l: 0.017, ankle_inv_r: 0.145, ankle_l: -0.162, ankle_r: -0.127,
    elbow_l: 0.0, elbow_r: 0.426, hip_add_l: 0.379, hip_add_r: -0.053, hip_flex_l: 0.609,
    hip_flex_r: 0.138, hip_rot_l: -0.281, hip_rot_r: 0.256, knee_l: 0.0, knee_r: 0.216}
  noise_1: {ankle_inv_l: 0.086, ankle_inv_r: -0.183, ankle_l: 0.304, ankle_r: -0.281,
    elbow_l: 0.136, elbow_r: 0.867, hip_add_l: -0.404, hip_add_r: 0.361, hip_flex_l: 0.175,
    hip_flex_r: 0.228, hip_rot_l: -0.084, hip_rot_r: 0.038, knee_l: 0.111, knee_r: 0.0}
