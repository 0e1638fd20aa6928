"""Byte-level protocols shared with the firmware: each module mirrors one C header and is tested against it.

- ``uart``: Crazyflie <-> SNN deck frames (``deck_firmware/protocol/cf_deck_uart.h``, docs/uart-protocol.md)
- ``usb``: ground station <-> SNN deck USB-serial frames and command payloads
  (``deck_firmware/protocol/deck_usb.h``, docs/usb-protocol.md)
- ``appstream``: the training-data stream on the CRTP app channel (docs/appchannel-stream.md)
"""
