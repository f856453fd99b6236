# I-23 MR landing gear, worst-case drop (thesis Sec. 3.6.5): 473 kg at 2.43 m/s (Table 3-1), the
# optimised 3-stage MR valve of Table 3-3 (AD57, Table 3-2) at a constant 55 kPa yield stress.
# The exchange step 50 us keeps the graph within 0.1 % of a monolithic stiff reference on peak
# force and stroke (the plugged MR valve leaves the oil column undamped: 100 us gives 6 %).
graph:
  description: "I-23 MR landing gear, worst-case drop (473 kg, 2.43 m/s), open-loop 55 kPa"
  mode: lockstep
  h: 5.0e-5
  duration: 0.6
  analysis: {skip_s: 0.0}
  # one process per node: composed, the strut's numpy step (the graph's whole cost) was measured 2.5x slower
  # (p50 40 ms against 16 ms a step); docs/performance.md
  process: per-node
drop_test:
  ros__parameters:
    model: drop_test
    m_p: 473.0
    m_w: 4.7
    L: 3120.0
    V_sink: 2.43
    c: 8.0e+6
    r: 2.26
strut:
  ros__parameters:
    model: oleo_strut
    flow_element: mr_valve
    P_a0: 9.5e+5
    v_a0: 170.0e-6
    v_10: 201.0e-6
    v_20: 132.0e-6
    a_2i: 10.18e-4
    a_2o: 13.85e-4
    m: 1.1
    beta: 1.7e+9
    rho: 3290.0
    viscosity: 0.1
    valve_gap: 0.59e-3
strut_controller:
  ros__parameters:
    model: open_loop
    tau_y: 55000.0
