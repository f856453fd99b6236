# The Ch. 6 SDOF HILS test (Sec. 6.3) with the damper *model* in place of the rig: the twin of
# hils_sdof_sim / hils_sdof_udp, which differ from it only in the damper line.
graph:
  description: "Ch. 6 SDOF isolator (80 kg, 78.5 kN/m), Butterworth 25 Hz input, linearised skyhook D_MR = 3 kNs/m with the 6 ms virtual velocity sensor (Sec. 6.3.2); damper model"
  mode: lockstep
  h: 0.001
  duration: 30.0
  seed: 1
  analysis: {skip_s: 2.0}
road:
  ros__parameters:
    model: filtered_noise
    shape: butter25
    # white noise of constant velocity amplitude through the 25 Hz Butterworth (Sec. 6.3); the thesis gives no
    # level: 0.35 m/s puts the RMS working space at 2-4.5 mm, the range of Fig. 6-8, with the Sec. 6.3 damping
    velocity_rms: 0.35
plant:
  ros__parameters:
    model: mass_isolator_ch6
damper:
  ros__parameters:
    model: mr_dynamic
    # Sec. 6.3: a zero-field damping ratio of 0.2 on this isolator (the Ch. 5 set gives 0.146): C_eq = 1002 Ns/m
    # at 5 Hz, 5 mm, 0 A (docs/damper_model.md, "The Ch. 6 SDOF set-up")
    C_post: 920.0
controller:
  ros__parameters:
    model: semi_active
    strategy: linearised_skyhook
    D: 3000.0
    # force generator gains tuned for our damper model by `mrs tune-fl` (sdof_linearised_skyhook.yaml)
    G: 0.000434
    B: 2.5
    # the virtual velocity sensor of Fig. 6-6: the rig's effective delay (mrs identify-actuator)
    sensor_delay_s: 0.006
