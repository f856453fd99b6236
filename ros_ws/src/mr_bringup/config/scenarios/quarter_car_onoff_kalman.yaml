# quarter_car_onoff on estimated states (issue 19): a body accelerometer (ADXL355-like) and a suspension travel
# sensor (mr_estimation's sensors node), a quarter-car Kalman filter with the damper force as known input
# (the estimator node; --set estimator.model=filtered_integration for the usual ECU estimate).
graph:
  description: "quarter car, motorway at 70 mph, MR damper with on/off skyhook (alpha 0, I_max 0.08 A), on estimated states (Kalman filter)"
  mode: lockstep
  h: 0.001
  duration: 30.0
  seed: 1
  analysis: {skip_s: 2.0}
  remap:  # the controller reads the estimates; the plant's true states stay on their own topics
    controller:
      plant/body_velocity: estimator/body_velocity
      plant/wheel_velocity: estimator/wheel_velocity
      damper/velocity: estimator/damper_velocity
road:
  ros__parameters:
    model: psd
    profile: motorway
plant:
  ros__parameters:
    model: quarter_car
sensors:
  ros__parameters:
    model: mems_and_travel
estimator:
  ros__parameters:
    model: kalman
damper:
  ros__parameters:
    model: mr_dynamic
controller:
  ros__parameters:
    model: semi_active
    strategy: onoff_skyhook
    alpha: 0.0
    I_max: 0.08
