# The Fig. 6-12 test (Sec. 6.4.1): the Carrera damper on the displacement rig, 5 mm / 4 Hz sine, linearised
# F_d = D v through the force generator with the thesis' gains for it; the force scaled by 0.36 as the plant and
# the controller of Sec. 6.4 see it.
graph:
  description: "displacement rig, 5 mm / 4 Hz sine, Carrera damper (force x 0.36), linearised F_d = D v with G = 0.001 A/N, B = 0.8 (Sec. 6.4.1, Fig. 6-12)"
  mode: lockstep
  h: 0.001
  duration: 2.0
  seed: 1
  analysis: {skip_s: 1.0}
road:
  ros__parameters:
    model: sine
    amplitude_m: 0.005
    freq_hz: 4.0
plant:
  ros__parameters:
    model: displacement_rig
damper:
  ros__parameters:
    model: mr_carrera
    force_scale: 0.36
controller:
  ros__parameters:
    model: semi_active
    strategy: linearised
    D: 6000.0
    G: 0.001
    B: 0.8
