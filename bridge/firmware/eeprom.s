; The default parameter block in the EEPROM ($B600-$B73F): the ring SOM with the project's settings.
; Written by `python -m bridge.firmware.build --eeprom` from OnboardParams.for_network("som")
; (neotorch/onboard.py); docs/onboard.md lists the fields. Program another block to change what the
; chip runs.
        .include "regs.inc"
        .section .eeprom, "a"
ee_block:
        .byte 0x4E, 0x01    ; magic, layout
        .byte 0x01, 0x00    ; start mode, network
        .byte 0x00, 0x01    ; seed
        .byte 0x40, 0x01, 0x3F, 0x03, 0x66    ; lr, radius, vigilance, resolution, threshold
        .byte 0x06, 0x10, 0x03    ; confirm, span, options
        .byte 0x0C, 0x19, 0x84    ; habituation: target, rate
        .byte 0xFE, 0x07, 0x12    ; recovery: target, rate (four cycles)
        .byte 0x66    ; gamma
        .byte 0x05, 0xDC    ; warm-up ms
        .byte 0x0F, 0xA0    ; settle ms
        .byte 0x00, 0x00, 0x01, 0xD7, 0x03, 0xAE, 0xFE, 0x29    ; turn ms per sensor
        .byte 0x7F, 0xC8    ; turn speed, checksum
        .byte 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00    ; (free)
; the TKM's kernel, K[d] = round(255 exp(-0.5 (d/255)^2 / width^2)), d = 0..255
        .byte 255, 255, 255, 255, 254, 254, 253, 253, 252, 251, 250, 249, 248, 247, 246, 244
        .byte 243, 241, 240, 238, 236, 234, 232, 230, 228, 226, 224, 222, 219, 217, 214, 212
        .byte 209, 207, 204, 201, 199, 196, 193, 190, 187, 185, 182, 179, 176, 173, 170, 167
        .byte 164, 161, 158, 155, 152, 149, 146, 143, 140, 137, 134, 131, 128, 125, 122, 119
        .byte 116, 113, 110, 108, 105, 102, 99, 97, 94, 92, 89, 86, 84, 82, 79, 77
        .byte 75, 72, 70, 68, 66, 64, 62, 60, 58, 56, 54, 52, 50, 48, 47, 45
        .byte 43, 42, 40, 39, 37, 36, 35, 33, 32, 31, 29, 28, 27, 26, 25, 24
        .byte 23, 22, 21, 20, 19, 18, 18, 17, 16, 15, 15, 14, 13, 13, 12, 11
        .byte 11, 10, 10, 9, 9, 9, 8, 8, 7, 7, 7, 6, 6, 6, 5, 5
        .byte 5, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3, 3, 2, 2, 2, 2
        .byte 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1
        .byte 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        .byte 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        .byte 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        .byte 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        .byte 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
