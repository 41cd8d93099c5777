# One thruster's fault (paper §3.4, SPEC §6).
uint8 LEFT=0
uint8 RIGHT=1

uint8 NONE=0          # healthy (in InjectFault: clears this thruster's fault)
uint8 PROPORTIONAL=1  # delivers effectiveness * commanded thrust (eq. 28)
uint8 LIMITING=2      # saturates at max_thrust (eq. 32)

uint8 thruster          # LEFT or RIGHT
uint8 kind              # NONE, PROPORTIONAL or LIMITING
float64 effectiveness   # lambda in [0, 1], used when kind == PROPORTIONAL
float64 max_thrust      # N, 0 < max_thrust < healthy maximum, used when kind == LIMITING
