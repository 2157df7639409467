# A key script for the playground: python -m latent_controller.play --character humanoid \
#     --record runs/play/demo.mp4 --script configs/play/demo_keys.yaml --seconds 10
# Each entry presses one key at t seconds of playback. Keys: a letter (R Q Z E O L B N V U),
# SPACE, LEFT or RIGHT (latent_controller/playground/keys.py has the table).
- {t: 0.5, key: U}      # muscles coloured by activation
- {t: 2.0, key: L}      # energy target up (+2 W/kg) ...
- {t: 2.2, key: L}      # ... twice
- {t: 3.0, key: Q}      # low speed
- {t: 4.0, key: LEFT}   # turn the travel direction 45 degrees left
- {t: 5.0, key: Q}      # Q again: stand
- {t: 5.5, key: N}      # a recorded goal posture
- {t: 7.0, key: B}      # back to the rest posture
- {t: 7.5, key: SPACE}  # pause ...
- {t: 8.0, key: SPACE}  # ... and go on
- {t: 8.5, key: V}      # latent from the prior (the goal is ignored)
- {t: 9.5, key: R}      # reset the character
