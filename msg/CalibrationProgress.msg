# laser_calibration's progress, after every cycle (~progress): how far the 1-sigma is from the target.
time stamp               # when the cycle ended
string mode              # the targets' mode (~mode): docking or survey
string state             # averaging (goes on), saved (done), refused (done, nothing saved; see the log)
uint32 cycle             # cycles run
uint32 scans             # scan pairs averaged at the current pose
float64 sigma_xy         # [m] this cycle's 1-sigma along the least constrained translation (NaN: not measured)
float64 sigma_yaw        # [rad] this cycle's yaw 1-sigma (NaN: not measured)
float64 target_xy        # [m] the 1-sigma the calibration averages down to (~mode, ~target_sigma_xy)
float64 target_yaw       # [rad] (~mode, ~target_sigma_yaw)
float64 seconds_elapsed  # [s] since the node started
float64 seconds_left     # [s] forecast from the 1-sigma's 1/sqrt(time) outlook (NaN: unknown); 0 once done
