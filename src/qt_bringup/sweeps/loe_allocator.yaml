# How much LoE on M1 until hover is lost (the thesis's sections 5.2.3 and 5.3), per allocation
# mode, with the UDE compensation on and off: 9 x 3 x 2 = 54 runs of ch5_loe40_hover (10 s).
# The supervisor stays on (epsilon_m of the vehicle: E_M from about 45 %). A run passes when
# the vehicle does not crash and loses less than 0.3 m of altitude after the fault (the
# scenario's fault_named criterion, for 40 % only, is left out).
scenario: ch5_loe40_hover
axes:
  events[0].value: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  allocator.mode: [clip, thesis_qp, wrench_qp]
  observer.enabled: [true, false]
set:
  success: {no_crash: true, max_altitude_loss: {below: 0.3}}
metrics_after: 4.5
