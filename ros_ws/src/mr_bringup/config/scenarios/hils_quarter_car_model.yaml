# The Ch. 6 quarter-car HILS test (Sec. 6.4) with the damper *model* in place of the rig: the twin of
# hils_quarter_car_sim / hils_quarter_car_udp, which differ from it only in the damper line.
graph:
  description: "Sec. 6.4 quarter car (250 kg, 25 kN/m, 35 kg, 157 kN/m), motorway 0-20 Hz, Carrera damper (force x 0.36), linearised modified skyhook D_MRm = 4 kNs/m, alpha = 0.4 (Table 6-1) with the 6 ms virtual velocity sensor; damper model"
  mode: lockstep
  h: 0.001
  duration: 30.0
  seed: 1
  analysis: {skip_s: 2.0}
road:
  ros__parameters:
    model: psd
    profile: motorway
    # Sec. 6.4: "frequency content between 0-20Hz"
    band_hi_hz: 20.0
plant:
  ros__parameters:
    model: quarter_car_ch6
damper:
  ros__parameters:
    model: mr_carrera
    # Sec. 6.4: the measured Carrera force scaled by 0.36 (zero-field damping ratio about 0.2)
    force_scale: 0.36
controller:
  ros__parameters:
    model: semi_active
    strategy: linearised_modified_skyhook
    D: 4000.0
    alpha: 0.4
    # the thesis' force generator gains for the Carrera damper (Sec. 6.4.1, Fig. 6-12)
    G: 0.001
    B: 0.8
    # the virtual velocity sensor of Fig. 6-6: the rig's effective delay (Sec. 6.4.2)
    sensor_delay_s: 0.006
