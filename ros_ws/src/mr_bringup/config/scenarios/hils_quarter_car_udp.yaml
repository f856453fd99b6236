# hils_quarter_car_sim over the UDP protocol (PROTOCOL.md): the bridge talks to udp_rig_sim, a real-time
# target serving the same simulated rig, over loopback.  Only the damper lines differ from hils_quarter_car_model.
graph:
  description: "Sec. 6.4 quarter car (250 kg, 25 kN/m, 35 kg, 157 kN/m), motorway 0-20 Hz, Carrera damper (force x 0.36), linearised modified skyhook D_MRm = 4 kNs/m, alpha = 0.4 (Table 6-1) with the 6 ms virtual velocity sensor; HILS bridge over UDP to udp_rig_sim"
  mode: lockstep
  h: 0.001
  duration: 30.0
  seed: 1
  nodes:
    damper: hils_bridge/hils_bridge_node
  companions:
    damper: hils_bridge/udp_rig_sim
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
    backend: udp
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
