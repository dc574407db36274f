# The MBM panda as a custom robot for `plansidecar serve --config`: the URDF carries no
# acceleration limits, so they are stated here -- the same values the built-in panda uses
# (Franka's published limits halved, as MoveIt's panda config does), in rad/s^2.
name: mbm_panda
urdf: panda.urdf
srdf: panda.srdf
package_dirs: [.]
default_group: panda_arm
acceleration_limits:
  panda_joint1: 7.5
  panda_joint2: 3.75
  panda_joint3: 5.0
  panda_joint4: 6.25
  panda_joint5: 7.5
  panda_joint6: 10.0
  panda_joint7: 10.0
