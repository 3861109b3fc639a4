# The section 5.4.1 leaf blower at several speeds at the vehicle, per allocation mode
# (6 x 3 = 18 runs of ch5_gust_qp, 20 s each).
scenario: ch5_gust_qp
axes:
  wind[0].speed_at_vehicle: [5.0, 10.0, 16.7, 20.0, 25.0, 30.0]
  allocator.mode: [clip, thesis_qp, wrench_qp]
metrics_after: 6.0
