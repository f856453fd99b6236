# Ch. 4 prototype MR strut on the Instron test machine (Sec. 4.3): current step 0.5 -> 1 A at a constant 0.1 m/s (Sec. 4.5.4, Fig. 4-16, Eq. 4-2).
# Family: ch4_velocity_step, ch4_current_step, ch4_stationary, ch4_sine_25mm, ch4_sine_10mm, ch4_half_sine
# (`mrs study ch4` runs the whole test programme and identifies the model from the bags).
graph:
  description: "Ch. 4 prototype strut: current step 0.5 -> 1 A at a constant 0.1 m/s (Sec. 4.5.4, Fig. 4-16, Eq. 4-2)"
  mode: lockstep
  h: 5e-05
  duration: 0.2
  analysis: {skip_s: 0.0}
test_machine:
  ros__parameters:
    model: instron
    t_start: 0.01
    programme: velocity_step
    velocity: 0.1
    travel: 0.02
    current: 0.5
    current_2: 1.0
    t_switch: 0.1
strut:
  ros__parameters:
    model: oleo_strut
    flow_element: mr_valve
    # the Ch. 4 prototype (STRUT_PRESETS["ch4_prototype"]): RALLYE strut, 7.5 bar, 173 ml of AD57, the Table 4-1
    # valve (one stage: active 5.79 mm, inactive 8.21 mm), the identified mu, beta, v_a0 and m of Ch. 4
    P_a0: 7.5e+5
    v_a0: 66.0e-6
    v_10: 93.0e-6
    v_20: 80.0e-6
    a_2i: 6.157521601035994e-4   # pi (28 mm)^2 / 4
    a_2o: 8.042477193189871e-4   # pi (32 mm)^2 / 4
    m: 1.33
    beta: 0.3e+9
    rho: 3290.0
    viscosity: 0.14
    valve_gap: 0.6e-3
    valve_mean_diameter: 20.42e-3
    valve_active_length: 5.79e-3
    valve_inactive_length: 8.21e-3
    seal_friction: 150.0        # assumed (Fig. 4-12 is not printed): in the force only, not in the pressures
    n_sub: 2                    # within 0.2 % of 10 substeps over the whole Ch. 4 programme, 5x faster
valve_field:
  ros__parameters:
    model: carlson
    tau_y_1A: 43000.0
    tau: 1.8e-3
