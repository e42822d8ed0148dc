# State of one robot module as reported on the module bus (or simulated).
# Modules are numbered from the head (1) to the tail (N).

# Status bit flags (uint16 status)
uint16 STATUS_TORQUE_ENABLED = 1     # servos energised
uint16 STATUS_MOVING = 2             # a joint is still travelling to its setpoint
uint16 STATUS_WATCHDOG_HOLD = 4      # module-side watchdog expired: holding position
uint16 STATUS_OVERLOAD = 8           # actuator at its force/torque limit
uint16 STATUS_LIMIT = 16             # setpoint clamped at a joint limit
uint16 STATUS_UNDERVOLTAGE = 32      # supply below the servo's operating range
uint16 STATUS_COMM_ERROR = 64        # rx errors since the last state read
uint16 STATUS_ESTOP = 128            # emergency stop latched (torque off)
uint16 STATUS_SILENT = 256           # module did not answer (driver-side flag)
uint16 STATUS_WALL_CONTACT = 512     # module touches a pipe wall (simulator only)

uint8 id                    # module number, 1 = head .. N = tail
float64 revolute_position   # rad, measured revolute joint (joint id between module id and id+1)
float64 linear_position     # m, measured linear joint extension (0 = retracted)
float64 revolute_setpoint   # rad, setpoint being tracked
float64 linear_setpoint     # m, setpoint being tracked
float32 current             # A, module supply current
float32 supply_voltage      # V, servo supply voltage measured at the module
uint16 status               # bit flags, STATUS_* above
uint32 rx_errors            # count of frames the module rejected (CRC, framing)
