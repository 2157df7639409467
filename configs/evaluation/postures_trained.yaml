# Runtime target postures inside the spread of the training goals (`evaluate --postures` with this file,
# or posture_model_check --postures): configs/latent/humanoid_scratch.yaml asks postures as the rest pose plus
# N(0, 0.4) per hip / knee / ankle / elbow joint, so these lie within ~1.4 of that std of the rest pose
# (postures.yaml's bent elbows, 1.57 rad, are 3.3 std away: a question the training never asked).
# The humanoid's rest pose: hip flexion 0.09, knee 0.17, ankle 0.09, elbow 0.26 rad.
humanoid:
  half_crouch:       # symmetric lower body, foot flat (ankle = knee - hip)
    {hip_flex_r: 0.3, knee_r: 0.6, ankle_r: 0.3, hip_flex_l: 0.3, knee_l: 0.6, ankle_l: 0.3}
  right_knee_bent:   # asymmetric lower body
    {hip_flex_r: 0.3, knee_r: 0.6, ankle_r: 0.3}
  elbows_0_8:
    {elbow_r: 0.8, elbow_l: 0.8}
