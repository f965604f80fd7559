rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    tpi_labels.experiment: '1'
    tpi_labels.generator: tpi-logs 0.1.0 sample
    tpi_labels.kind: demonstration
    tpi_labels.scene: sample experiment 1
    tpi_labels.seed: '0'
    tpi_labels.subject: '1'
    tpi_labels.trial: '1'
  duration:
    nanoseconds: 3050308501
  files:
  - duration:
      nanoseconds: 3050308501
    message_count: 435
    path: exp1_subj01_ros2.db3
    starting_time:
      nanoseconds_since_epoch: 1700006059999691499
  message_count: 435
  relative_file_paths:
  - exp1_subj01_ros2.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700006059999691499
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /tpi/demo_info
      offered_qos_profiles: []
      serialization_format: cdr
      type: tpi_msgs/msg/DemoInfo
      type_description_hash: 
        RIHS01_cd43645f1e2e02e31dc8d7b70c7478a4f73dc8ba187712f4577030352c7a1a30
  - message_count: 62
    topic_metadata:
      name: /stereo/right/camera_info
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  - message_count: 62
    topic_metadata:
      name: /stereo/right/image_raw/compressed
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CompressedImage
      type_description_hash: 
        RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a
  - message_count: 62
    topic_metadata:
      name: /tpi/ground_truth/right/markers
      offered_qos_profiles: []
      serialization_format: cdr
      type: tpi_msgs/msg/TrackedMarkers
      type_description_hash: 
        RIHS01_07486a148bc27143aae81a103f3e5dc641c387063df2255c3888b24dabb7d70a
  - message_count: 62
    topic_metadata:
      name: /stereo/left/camera_info
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  - message_count: 62
    topic_metadata:
      name: /stereo/left/image_raw/compressed
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CompressedImage
      type_description_hash: 
        RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a
  - message_count: 62
    topic_metadata:
      name: /tpi/ground_truth/left/markers
      offered_qos_profiles: []
      serialization_format: cdr
      type: tpi_msgs/msg/TrackedMarkers
      type_description_hash: 
        RIHS01_07486a148bc27143aae81a103f3e5dc641c387063df2255c3888b24dabb7d70a
  - message_count: 62
    topic_metadata:
      name: /tpi/ground_truth/markers
      offered_qos_profiles: []
      serialization_format: cdr
      type: tpi_msgs/msg/TrackedMarkers
      type_description_hash: 
        RIHS01_07486a148bc27143aae81a103f3e5dc641c387063df2255c3888b24dabb7d70a
  version: 9
