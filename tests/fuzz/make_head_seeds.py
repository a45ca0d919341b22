#!/usr/bin/env python3
"""Writes the seed inputs of fuzz_head_frame and fuzz_head_tcp: frames and replies as the sensor head sends
them (docs/protocol.md, "Sensor head (USB and TCP)"). Run it after a change of the frame or message layout:
  python3 tests/fuzz/make_head_seeds.py"""
import pathlib
import struct
import zlib

HERE = pathlib.Path(__file__).resolve().parent / "corpus"
FRAME_MAGIC, REPLY_MAGIC = 0x46484D53, 0x52484D53
FRAME_VERSION, FRAME_HEADER = 2, 52
CRC_OFFSET = 48


GREY8, RGB8 = 1, 2


def frame(counter, width, height, laser=1, turntable=0, carriage=0, exposure=1000, gain=0, pixel_format=GREY8,
          payload=None):
    channels = 3 if pixel_format == RGB8 else 1
    pixels = bytes((i * 7 + counter) & 0xFF for i in range(width * height * channels)) if payload is None \
        else payload
    header = struct.pack("<IHHIIQBBHHHIiiI", FRAME_MAGIC, FRAME_VERSION, FRAME_HEADER, counter, counter + 1,
                         1000 * counter, laser, pixel_format, gain, width, height, len(pixels), turntable,
                         carriage, exposure)
    assert len(header) == CRC_OFFSET
    crc = zlib.crc32(header + pixels) & 0xFFFFFFFF
    return header + struct.pack("<I", crc) + pixels


def reply(code, sequence, payload=b"", status=0):
    return struct.pack("<IBBHI", REPLY_MAGIC, code, status, sequence, len(payload)) + payload


def write(target, name, first_byte, body):
    folder = HERE / target
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(bytes([first_byte]) + body)


two = frame(0, 8, 6, turntable=100) + frame(1, 8, 6, laser=0, turntable=200)
bad_crc = bytearray(two)
bad_crc[FRAME_HEADER + 3] ^= 0x5A
# first byte: bit 0 = replies allowed (TCP), the rest = chunk size - 1
write("fuzz_head_frame", "usb_two_frames.bin", 0x20, two)
write("fuzz_head_frame", "usb_bad_crc.bin", 0x80, bytes(bad_crc))
write("fuzz_head_frame", "usb_garbage_resync.bin", 0x0A, b"\x01\x02SMH\x00garbage" + frame(4, 5, 5))
write("fuzz_head_frame", "tcp_reply_and_frame.bin", 0x13, reply(7, 1, bytes(28)) + frame(2, 5, 5))
# A colour frame, then a colour header with a grey-sized payload (rejected), then a grey frame.
write("fuzz_head_frame", "usb_rgb_frame.bin", 0x20,
      frame(0, 3, 2, laser=0, turntable=12800, carriage=40000, exposure=10000, pixel_format=RGB8)
      + frame(1, 3, 2, laser=0, pixel_format=RGB8, payload=bytes(6)) + frame(2, 3, 2))

identity = b"scanmesh SH-1 sim".ljust(20, b"\0")
identity = struct.pack("<HHHHHH", 1, 1, 2, 8, 6, 0) + b"SMH-SIM-0001".ljust(16, b"\0") + identity
session = reply(1, 1, identity) + reply(7, 2, bytes(28)) + reply(5, 3) + two
# first byte: bit 0 = the peer falls silent after sending (else it hangs up), the rest = chunk size - 1
write("fuzz_head_tcp", "replies_then_frames.bin", 127, session)
write("fuzz_head_tcp", "byte_by_byte_then_silent.bin", 1, session)
write("fuzz_head_tcp", "stale_reply_flood.bin", 255, reply(1, 9, identity) * 40)
write("fuzz_head_tcp", "in_use.bin", 0, reply(0, 0, b"10.0.0.7:5000", status=4))
