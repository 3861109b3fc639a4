# How much LoE on M1 until hover is lost (the thesis's sections 5.2.3 and 5.3), per allocation
# mode, with the UDE compensation on and off: 9 x 3 x 2 = 54 runs of ch5_loe40_hover (10 s).
# The supervisor stays on (epsilon_m of the vehicle: E_M from about 45 %).
scenario: ch5_loe40_hover
axes:
  events[0].value: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  allocator.mode: [clip, thesis_qp, wrench_qp]
  observer.enabled: [true, false]
metrics_after: 4.5
