# plumbd field config (installed as /etc/plumb/plumbd.yaml): a real VLP-16 and IMU over DDS (or the
# IMU over CAN), pose and health out. The study's estimator settings and the VLP-16's sensor
# numbers come from the included files; what follows sets what differs on a real vehicle, where
# FAST-LIO2's Velodyne defaults apply, and the daemon's own settings. Simulator-only choices
# (ground truth topic, the simulated rig's exact extrinsic) are in vlp16.yaml / sim.yaml.
include: [base/estimator.yaml, rigs/vlp16.yaml]   # the study's estimator, the VLP-16; below wins

common:
    gt_topic: ""                       # no ground truth in the field

preprocess:
    blind: 2.0                         # m; FAST-LIO2 velodyne.yaml value, drops returns from the vehicle and the mount

mapping:
    # Placeholder mounting: measure t_imu_lidar and R_imu_lidar of your rig and write them here
    # (FAST-LIO2 users port theirs as they are: same keys, same convention).
    extrinsic_est_en: false            # FAST-LIO2 velodyne.yaml value; true refines a rough extrinsic online
    extrinsic_T: [0.0, 0.0, 0.0]       # m; t_imu_lidar, the LiDAR origin in the IMU frame
    extrinsic_R: [1, 0, 0,             # R_imu_lidar row 1; identity: LiDAR axes along the IMU's
                  0, 1, 0,             # row 2
                  0, 0, 1]             # row 3

service:
    imu_ring_capacity: 4096            # IMU samples; 4 s at 1 kHz if the estimator stalls (power of two)
    scan_ring_capacity: 4              # preprocessed scans waiting; older than that is stale (power of two)
    output_ring_capacity: 64           # results waiting for the publisher (power of two)
    log_ring_capacity: 256             # log records from the estimator thread (power of two)
    max_scan_points: 0                 # raw points per cloud; 0: estimator.max_scan_points
    sync_wait_s: 0.05                  # s a scan waits for IMU to cover its end (a 200 Hz IMU needs 5 ms)
    late_scan_s: 0.5                   # s behind the processed IMU: the scan is dropped whole
    log_level: info                    # trace|debug|info|warn|error|off
    log_repeat_period_s: 5.0           # s; repeats of one message inside it are counted, not written
    status_period_s: 10.0              # s between status lines in the journal and STATUS=
    sched_fifo_priority: 0             # 1..99 with systemd/plumbd-realtime.conf; 0: normal scheduling
    cpu_affinity: ""                   # e.g. "2,3"; "": any CPU
    watchdog: true                     # kick systemd's watchdog (WatchdogSec) while the loop progresses
    stall_timeout_s: 2.0               # s without progress: stop kicking, systemd restarts plumbd
    trajectory_path: ""                # TUM file to append poses to (under /var/lib/plumb), "": none
    cloud_every_n: 0                   # registered cloud every n-th scan, 0: none

# IMU over SocketCAN instead of DDS, and a health heartbeat frame for the vehicle's supervisor.
# Frame layout (ids, byte offsets, scale, endianness, counter, checksum): io/include/plumb/io/
# can_config.hpp. With can.enabled the DDS IMU topic is not read.
can:
    enabled: false
    interface: can0
    imu_map:
        mode: split                    # split: accel and gyro frames; combined: one frame
        accel_id: 0x100
        gyro_id: 0x101
        value_bytes: 2
        signed: true
        big_endian: false
        accel_scale: [0.001, 0.001, 0.001]    # m/s^2 per count
        gyro_scale: [1e-4, 1e-4, 1e-4]        # rad/s per count
        max_pair_dt: 0.002                    # s between the accel and gyro frame of one sample
    heartbeat:
        enabled: false
        id: 0x180
        rate: 10                       # Hz
        checksum: xor
