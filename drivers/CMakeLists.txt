# wheelleg::drivers: CAN transports (SocketCAN, virtual bus), motor codecs, actuators,
# emulators, IMU. Knows no control code.
wheelleg_add_module(drivers
  SOURCES
    src/can_transport.cpp
    src/codec_status.cpp
    src/dm_codec.cpp
    src/dji_codec.cpp
    src/lk_codec.cpp
    src/can_config.cpp
    src/joint_units.cpp
    src/virtual_bus.cpp
    src/motor_bus.cpp
    src/motor_emulator.cpp
    src/socketcan.cpp
    src/imu.cpp
    src/candump_log.cpp
  PUBLIC_DEPS wheelleg::common Threads::Threads)
