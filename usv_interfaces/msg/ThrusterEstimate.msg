# One thruster as the fault estimator sees it after one transition (in FaultEstimatorStatus).
uint8 thruster                  # ThrusterFault.LEFT or RIGHT
float64 commanded               # N, the command over the period (healthy saturation applied)
float64 delivered               # N, the thrust the calibrated residual says was delivered
float64 innovation              # N, delivered minus the current model's prediction
float64 drift                   # N, the CUSUM's drift nu (the least change detected)
float64 threshold               # N, the CUSUM's threshold h
float64 cusum_deficit           # N, the detection statistic for a loss of thrust
float64 cusum_surplus           # N, the statistic for a regained thrust (a fault cleared)
uint8 kind                      # the decision: ThrusterFault.NONE, PROPORTIONAL or LIMITING
float64 confidence              # 0..1: the decided model's Akaike weight (healthy: 1 - statistic / h)
float64 effectiveness           # lambda_hat (1 unless PROPORTIONAL)
float64 effectiveness_std       # its standard deviation (NaN unless PROPORTIONAL)
float64 max_thrust              # N, T_max_hat (0 unless LIMITING)
float64 max_thrust_std          # N (NaN unless LIMITING)
bool max_thrust_observable      # LIMITING: the command exceeded the cap within the last second;
                                # false: the estimate is held ("unobservable so far" since then)
uint32 binding_samples          # LIMITING: samples of the segment where the cap binds
float64 onset                   # s, sim time of the current fault segment's change (NaN: healthy)
uint32 segment_samples          # samples the current decision rests on (0: healthy)
