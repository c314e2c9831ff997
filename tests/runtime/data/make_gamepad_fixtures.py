#!/usr/bin/env python3
"""Writes the recorded evdev streams used by tests/runtime/test_gamepad.cpp.

Run from this directory:  python3 make_gamepad_fixtures.py
Each file is a sequence of Linux `struct input_event` (linux/input.h) as the kernel delivers it
on 64-bit Linux: struct timeval (int64 tv_sec, int64 tv_usec), uint16 type, uint16 code,
int32 value, little-endian, 24 bytes per event (struct format '<qqHHi').

The streams are what a pad whose axes report -1000..1000 (EVIOCGABS) sends; the test config
uses those ranges. Codes (linux/input-event-codes.h): EV_SYN 0 (SYN_REPORT 0, SYN_DROPPED 3),
EV_KEY 1, EV_ABS 3, EV_MSC 4 (MSC_SCAN 4); ABS_Y 1, ABS_RX 3, ABS_RY 4; BTN_SOUTH 0x130,
BTN_EAST 0x131, BTN_NORTH 0x133, BTN_TL 0x136, BTN_START 0x13b.
"""
import struct

EV_SYN, EV_KEY, EV_ABS, EV_MSC = 0, 1, 3, 4
SYN_REPORT, SYN_DROPPED = 0, 3
ABS_Y, ABS_RX, ABS_RY = 1, 3, 4
MSC_SCAN = 4
BTN_SOUTH, BTN_EAST, BTN_NORTH, BTN_TL, BTN_START = 0x130, 0x131, 0x133, 0x136, 0x13B


def write(name, frames):
    """frames: list of (time_s, [(type, code, value), ...]); a SYN_REPORT ends each frame
    unless the frame's last event is already an EV_SYN."""
    with open(name, "wb") as f:
        for t, events in frames:
            sec, usec = int(t), int(round((t - int(t)) * 1e6))
            if not events or events[-1][0] != EV_SYN:
                events = events + [(EV_SYN, SYN_REPORT, 0)]
            for typ, code, value in events:
                f.write(struct.pack("<qqHHi", sec, usec, typ, code, value))


# drive.bin: deadman, drive forward and turn right, stand-up button (with an autorepeat and a
# scan code, both ignored), legs long, sticks back into the deadzone, deadman released.
write("gamepad_drive.bin", [
    (10.000, [(EV_MSC, MSC_SCAN, 90004), (EV_KEY, BTN_TL, 1)]),
    (10.010, [(EV_ABS, ABS_Y, -550), (EV_ABS, ABS_RX, 1000)]),
    (10.020, [(EV_KEY, BTN_START, 1)]),
    (10.025, [(EV_KEY, BTN_START, 2)]),
    (10.030, [(EV_KEY, BTN_START, 0), (EV_ABS, ABS_RY, -1000)]),
    (10.040, [(EV_ABS, ABS_Y, 50), (EV_ABS, ABS_RX, 0)]),
    (10.050, [(EV_KEY, BTN_TL, 0)]),
])

# estop.bin: the E-stop is pressed and released within one poll period.
write("gamepad_estop.bin", [
    (20.000, [(EV_KEY, BTN_TL, 1)]),
    (20.004, [(EV_KEY, BTN_EAST, 1)]),
    (20.008, [(EV_KEY, BTN_EAST, 0)]),
])

# dropped.bin: the kernel buffer overflows (SYN_DROPPED) while the stick moves and the deadman is
# released; the events up to the next SYN_REPORT are lost.
write("gamepad_dropped.bin", [
    (30.000, [(EV_KEY, BTN_TL, 1), (EV_ABS, ABS_Y, -1000)]),
    (30.010, [(EV_ABS, ABS_Y, -500), (EV_SYN, SYN_DROPPED, 0), (EV_ABS, ABS_Y, -800),
              (EV_KEY, BTN_TL, 0), (EV_SYN, SYN_REPORT, 0)]),
    (30.020, [(EV_ABS, ABS_Y, -1000)]),
    (30.030, [(EV_KEY, BTN_TL, 1)]),
])
