# The study's estimator settings (DESIGN.md §1-§2), shared by every shipped config: the use-case
# files (vlp16.yaml, os1-64.yaml, avia.yaml, sim.yaml, plumbd.yaml) include this file and a rig
# from rigs/. Keys a file sets after its `include:` override these.

common:
    time_sync_en: false                # plumb has no software time sync; synchronise the clocks (PTP, trigger)
    time_offset_lidar_to_imu: 0.0      # s, added to LiDAR stamps; 0 for sensors on one clock
    lid_stamp: header                  # scan stamps from the header; record_time: the bag's record time (zero/stuck header stamps)
    imu_stamp: header                  # IMU stamps from the header; record_time: the bag's record time

preprocess:
    scan_stamp: auto                   # per-point times from the header stamp; first_point / last_point / absolute for other drivers

mapping:
    filter_size_map: 0.5               # m; on-map downsampling, FAST-LIO2's launch value
    max_iteration: 3                   # IEKF iterations, FAST-LIO2's launch value

estimator:
    layout: online                     # the study's recommendation: g and b_a stay in the state
    gravity_mps2: 9.809                # m/s^2; |g| (the study's value, which the simulator uses)
    bias_acc0: [0.0, 0.0, 0.0]         # m/s^2; b_a used only by the fix_ba layouts
    deskew_yaw_fallback: false         # the rigs have per-point time, so no fallback is needed
    threads: 2                         # matching and deskew on 2 threads (same bits as 1); 1 with a SCHED_FIFO, CPU-pinned plumbd
    init:
        window_s: 1.0                  # s; static averaging window, the start must stand still longer
        gravity_aligned_world: true    # world z against g0
        rescale_acc: false             # no FAST-LIO2 hidden acc scale; IMUs report m/s^2
    map:
        voxel_size: 1.0                # m; hash cell edge, 2x filter_size_map (8 sub-voxels per cell)
        max_points_per_voxel: 20       # points kept per cell
        capacity_voxels: 200000        # cells; bounds memory, LRU eviction beyond
        nearby: 19                     # cells searched: the cell, 6 faces, 12 edges (covers sqrt(5) m)
