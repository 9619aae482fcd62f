"""An emulated 68HC11 board: the ``m68hc11`` CPU core with our own peripherals, running the firmware image."""
