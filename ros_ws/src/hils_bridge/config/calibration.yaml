# Channel calibration of the HILS rig I/O (engineering units <-> channel units).
#   channel value = gain * engineering value + offset, limited to [min, max] (the converter's range)
# unit "V" carries the value as a float; unit "counts" rounds it to an integer converter code.
# This default describes the rig of thesis Sec. 6.2: +/-10 V analog I/O, an actuator LVDT of
# +/-50 mm, a +/-25 kN load cell and a Kepco BOP current amplifier (+/-6 A) in current mode.
version: 1
channels:
  displacement_demand: {gain: 200.0, offset: 0.0, min: -10.0, max: 10.0, unit: V}   # V/m, D/A to the servo controller
  current_demand:      {gain: 1.6666666666666667, offset: 0.0, min: -10.0, max: 10.0, unit: V}  # V/A, D/A to the amplifier
  displacement:        {gain: 200.0, offset: 0.0, min: -10.0, max: 10.0, unit: V}   # V/m, actuator LVDT
  force:               {gain: 4.0e-4, offset: 0.0, min: -10.0, max: 10.0, unit: V}  # V/N, load cell
  current:             {gain: 1.6666666666666667, offset: 0.0, min: -10.0, max: 10.0, unit: V}  # V/A, amplifier monitor
