# Ostrich: ~65 kg, trunk (root, named pelvis) at 1.2 m, head ~2.2 m; 12 bodies, 24 joint DoF + free
# root, 46 muscles (15 per leg, 16 neck).  Frames: x forward, y left, z up; at zero joint angles
# every body frame has world orientation and the bird stands in its natural posture: femur
# forward-down, tibiotarsus backward-down (high knee bent forward), tarsometatarsus forward-down
# (the intertarsal joint is the "backward knee"), toes flat.  Right side written once (mirror).
# Sign conventions: positive = flexion (hip: femur forward; knee: tibiotarsus back; intertarsal:
# tarsometatarsus forward/up; toe: toes curl down), adduction / internal rotation (hip), ventral
# flexion (neck pitch), right lateral bending (neck_lat), head turn left (head_yaw).
name: ostrich
description: Muscle-actuated ostrich, long neck (3 segments + head) and digitigrade legs, 46 via-point muscles.
root_height: 1.2001

joint_defaults: {damping: 1.0, armature: 0.02, stiffness: 0.0}
muscle_defaults: {timeconst: [0.01, 0.04]}

bones:
  - name: pelvis          # trunk + synsacrum
    parent: null
    mass: 38.0
    geoms:
      - {type: ellipsoid, pos: [0.05, 0, 0.05], size: [0.42, 0.22, 0.22]}

  - name: femur_r
    parent: pelvis
    mirror: true
    pos: [0.0, -0.12, -0.05]
    mass: 6.5
    joints:
      - {name: hip_flex_r, axis: [0, -1, 0], range: [-40, 60], damping: 3.0}
      - {name: hip_add_r, axis: [1, 0, 0], range: [-30, 20], damping: 3.0}
      - {name: hip_rot_r, axis: [0, 0, 1], range: [-25, 25], damping: 3.0}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.15, 0, -0.24], size: [0.075]}

  - name: tibiotarsus_r
    parent: femur_r
    mirror: true
    pos: [0.15, 0.0, -0.24]
    mass: 4.0
    joints:
      - {name: knee_r, axis: [0, 1, 0], range: [-40, 50], damping: 2.0}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, -0.06, 0, -0.16], size: [0.065]}    # muscle belly
      - {type: capsule, fromto: [-0.06, 0, -0.16, -0.17, 0, -0.45], size: [0.035]}

  - name: tarsometatarsus_r
    parent: tibiotarsus_r
    mirror: true
    pos: [-0.17, 0.0, -0.45]
    mass: 1.2
    joints:
      - {name: intertarsal_r, axis: [0, -1, 0], range: [-20, 100], damping: 1.5}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.06, 0, -0.42], size: [0.025]}

  - name: toes_r
    parent: tarsometatarsus_r
    mirror: true
    pos: [0.06, 0.0, -0.42]
    mass: 0.4
    joints:
      - {name: toe_r, axis: [0, 1, 0], range: [-90, 40], damping: 0.5}

  - name: neck1
    parent: pelvis
    pos: [0.40, 0.0, 0.15]
    mass: 0.9
    joints:
      - {name: neck1_pitch, axis: [0, 1, 0], range: [-40, 40], damping: 0.5, armature: 0.01}
      - {name: neck1_lat, axis: [1, 0, 0], range: [-40, 40], damping: 0.5, armature: 0.01}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.12, 0, 0.22], size: [0.05]}

  - name: neck2
    parent: neck1
    pos: [0.12, 0.0, 0.22]
    mass: 0.6
    joints:
      - {name: neck2_pitch, axis: [0, 1, 0], range: [-40, 40], damping: 0.3, armature: 0.01}
      - {name: neck2_lat, axis: [1, 0, 0], range: [-40, 40], damping: 0.3, armature: 0.01}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0.05, 0, 0.28], size: [0.04]}

  - name: neck3
    parent: neck2
    pos: [0.05, 0.0, 0.28]
    mass: 0.4
    joints:
      - {name: neck3_pitch, axis: [0, 1, 0], range: [-40, 40], damping: 0.3, armature: 0.01}
      - {name: neck3_lat, axis: [1, 0, 0], range: [-40, 40], damping: 0.3, armature: 0.01}
    geoms:
      - {type: capsule, fromto: [0, 0, 0, 0, 0, 0.28], size: [0.035]}

  - name: head
    parent: neck3
    pos: [0.0, 0.0, 0.28]
    mass: 0.4
    joints:
      - {name: head_pitch, axis: [0, 1, 0], range: [-50, 50], damping: 0.2, armature: 0.01}
      - {name: head_yaw, axis: [0, 0, 1], range: [-60, 60], damping: 0.2, armature: 0.01}
    geoms:
      - {type: sphere, pos: [0.03, 0, 0.03], size: [0.06]}
      - {type: capsule, fromto: [0.06, 0, 0.02, 0.16, 0, 0.0], size: [0.02]}    # beak

end_effectors:
  - {name: foot_r, bone: toes_r, kind: foot, mirror: true,
     geom: {type: box, pos: [0.07, 0, -0.02], size: [0.10, 0.05, 0.02]}}

rest_pose: {}

muscles:
  # ---------------------------------------------------------------- leg (per side)
  - name: iliotib_cran_r         # hip flexion, knee extension
    mirror: true
    force: 1500
    path:
      - {bone: pelvis, pos: [0.25, -0.08, 0.05]}
      - {bone: tibiotarsus_r, pos: [0.05, -0.01, -0.03]}
  - name: iliotib_lat_r          # hip extension, knee extension
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.25, -0.12, 0.05]}
      - {bone: femur_r, pos: [0.19, -0.06, -0.20]}
      - {bone: tibiotarsus_r, pos: [0.05, -0.03, -0.05]}
  - name: iliofib_r              # hip extension, knee flexion
    mirror: true
    force: 3000
    path:
      - {bone: pelvis, pos: [-0.22, -0.12, 0.0]}
      - {bone: femur_r, pos: [0.12, -0.05, -0.22]}
      - {bone: tibiotarsus_r, pos: [-0.02, -0.04, -0.12]}
  - name: flex_cruris_lat_r      # hip extension, knee flexion
    mirror: true
    force: 2500
    path:
      - {bone: pelvis, pos: [-0.35, -0.10, -0.02]}
      - {bone: tibiotarsus_r, pos: [-0.03, -0.03, -0.10]}
  - name: flex_cruris_med_r
    mirror: true
    force: 1500
    path:
      - {bone: pelvis, pos: [-0.30, -0.06, -0.10]}
      - {bone: tibiotarsus_r, pos: [-0.03, 0.02, -0.10]}
  - name: iliofem_ext_r          # hip abduction
    mirror: true
    force: 800
    path:
      - {bone: pelvis, pos: [0.0, -0.17, 0.10]}
      - {bone: femur_r, pos: [0.03, -0.06, -0.04]}
  - name: puboisch_fem_r         # hip adduction
    mirror: true
    force: 1500
    path:
      - {bone: pelvis, pos: [-0.15, -0.05, -0.15]}
      - {bone: femur_r, pos: [0.07, 0.03, -0.12]}
  - name: iliotroch_r            # hip internal rotation
    mirror: true
    force: 800
    path:
      - {bone: pelvis, pos: [0.15, -0.10, 0.0]}
      - {bone: femur_r, pos: [0.02, -0.06, -0.02]}
  - name: obturator_r            # hip external rotation
    mirror: true
    force: 600
    path:
      - {bone: pelvis, pos: [-0.10, -0.07, -0.10]}
      - {bone: femur_r, pos: [-0.02, -0.05, -0.02]}
  - name: femorotib_r            # knee extension
    mirror: true
    force: 4000
    path:
      - {bone: femur_r, pos: [0.08, 0.0, -0.10]}
      - {bone: tibiotarsus_r, pos: [0.06, 0.0, 0.02]}      # patella
      - {bone: tibiotarsus_r, pos: [0.05, 0.0, -0.06]}
  - name: gastroc_lat_r          # intertarsal extension, knee flexion
    mirror: true
    force: 3000
    path:
      - {bone: femur_r, pos: [0.12, -0.04, -0.23]}
      - {bone: tibiotarsus_r, pos: [-0.06, -0.02, -0.30]}
      - {bone: tibiotarsus_r, pos: [-0.21, -0.01, -0.44]}  # behind the intertarsal joint
      - {bone: tarsometatarsus_r, pos: [-0.03, 0.0, -0.06]}
  - name: gastroc_med_r          # intertarsal extension
    mirror: true
    force: 2500
    path:
      - {bone: tibiotarsus_r, pos: [0.03, 0.03, -0.05]}
      - {bone: tibiotarsus_r, pos: [-0.06, 0.02, -0.30]}
      - {bone: tibiotarsus_r, pos: [-0.21, 0.01, -0.44]}
      - {bone: tarsometatarsus_r, pos: [-0.03, 0.0, -0.06]}
  - name: tib_cran_r             # intertarsal flexion
    mirror: true
    force: 2000
    path:
      - {bone: tibiotarsus_r, pos: [0.03, -0.01, -0.08]}
      - {bone: tibiotarsus_r, pos: [-0.13, 0.0, -0.43]}    # in front of the intertarsal joint
      - {bone: tarsometatarsus_r, pos: [0.03, 0.0, -0.08]}
  - name: flex_dig_r             # toe flexion, intertarsal extension
    mirror: true
    force: 1500
    path:
      - {bone: tibiotarsus_r, pos: [-0.04, 0.0, -0.20]}
      - {bone: tibiotarsus_r, pos: [-0.21, 0.0, -0.45]}
      - {bone: tarsometatarsus_r, pos: [-0.02, 0.0, -0.40]}
      - {bone: toes_r, pos: [0.0, 0.0, -0.035]}             # under the toe joint
      - {bone: toes_r, pos: [0.13, 0.0, -0.03]}
  - name: ext_dig_r              # toe extension, intertarsal flexion
    mirror: true
    force: 800
    path:
      - {bone: tibiotarsus_r, pos: [0.03, 0.0, -0.15]}
      - {bone: tibiotarsus_r, pos: [-0.13, 0.0, -0.43]}
      - {bone: tarsometatarsus_r, pos: [0.08, 0.0, -0.40]}
      - {bone: toes_r, pos: [0.10, 0.0, 0.01]}
  # ---------------------------------------------------------------- neck: dorsal (extension), ventral
  # (flexion) and lateral (bending) muscles across each of the four neck joints
  - name: neck1_dorsal
    force: 400
    path:
      - {bone: pelvis, pos: [0.30, 0.0, 0.22]}
      - {bone: neck1, pos: [0.025, 0.0, 0.13]}
  - name: neck1_ventral
    force: 250
    path:
      - {bone: pelvis, pos: [0.46, 0.0, 0.10]}
      - {bone: neck1, pos: [0.095, 0.0, 0.09]}
  - name: neck1_lat_r
    mirror: true
    force: 200
    path:
      - {bone: pelvis, pos: [0.38, -0.06, 0.12]}
      - {bone: neck1, pos: [0.06, -0.04, 0.11]}
  - name: neck2_dorsal
    force: 300
    path:
      - {bone: neck1, pos: [0.06, 0.0, 0.16]}
      - {bone: neck2, pos: [-0.015, 0.0, 0.14]}
  - name: neck2_ventral
    force: 200
    path:
      - {bone: neck1, pos: [0.16, 0.0, 0.15]}
      - {bone: neck2, pos: [0.055, 0.0, 0.14]}
  - name: neck2_lat_r
    mirror: true
    force: 150
    path:
      - {bone: neck1, pos: [0.10, -0.04, 0.15]}
      - {bone: neck2, pos: [0.025, -0.035, 0.14]}
  - name: neck3_dorsal
    force: 200
    path:
      - {bone: neck2, pos: [0.005, 0.0, 0.20]}
      - {bone: neck3, pos: [-0.035, 0.0, 0.14]}
  - name: neck3_ventral
    force: 120
    path:
      - {bone: neck2, pos: [0.085, 0.0, 0.20]}
      - {bone: neck3, pos: [0.035, 0.0, 0.14]}
  - name: neck3_lat_r
    mirror: true
    force: 100
    path:
      - {bone: neck2, pos: [0.045, -0.035, 0.20]}
      - {bone: neck3, pos: [0.0, -0.035, 0.14]}
  - name: head_dorsal
    force: 100
    path:
      - {bone: neck3, pos: [-0.03, 0.0, 0.22]}
      - {bone: head, pos: [-0.03, 0.0, 0.05]}
  - name: head_ventral
    force: 60
    path:
      - {bone: neck3, pos: [0.03, 0.0, 0.22]}
      - {bone: head, pos: [0.05, 0.0, -0.01]}
  - name: head_lat_r             # turns the head right
    mirror: true
    force: 60
    path:
      - {bone: neck3, pos: [0.02, -0.07, 0.24]}
      - {bone: head, pos: [0.04, -0.03, 0.03]}
