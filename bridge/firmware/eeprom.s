; The default parameter block in the EEPROM ($B600-$B7FF): the ring SOM with the project's settings.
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
; the TKM's kernel, K[d] = round(16383 exp(-0.5 (d/255)^2 / width^2)), d = 0..223
        .word 16383, 16380, 16370, 16355, 16333, 16304, 16270, 16229
        .word 16183, 16130, 16071, 16006, 15936, 15859, 15777, 15689
        .word 15596, 15498, 15394, 15285, 15170, 15051, 14927, 14799
        .word 14666, 14528, 14387, 14241, 14091, 13937, 13780, 13620
        .word 13456, 13289, 13118, 12946, 12770, 12592, 12412, 12230
        .word 12045, 11859, 11671, 11482, 11292, 11100, 10908, 10715
        .word 10521, 10326, 10132, 9937, 9742, 9547, 9353, 9159
        .word 8966, 8773, 8581, 8390, 8201, 8012, 7825, 7639
        .word 7455, 7272, 7091, 6912, 6735, 6560, 6387, 6216
        .word 6048, 5882, 5718, 5556, 5397, 5241, 5087, 4936
        .word 4787, 4641, 4498, 4358, 4220, 4085, 3953, 3824
        .word 3697, 3574, 3453, 3335, 3219, 3107, 2997, 2890
        .word 2786, 2685, 2586, 2490, 2396, 2305, 2217, 2132
        .word 2048, 1968, 1889, 1814, 1740, 1669, 1600, 1534
        .word 1469, 1407, 1347, 1289, 1233, 1179, 1127, 1077
        .word 1028, 982, 937, 894, 853, 813, 774, 738
        .word 702, 669, 636, 605, 575, 547, 519, 493
        .word 468, 444, 421, 399, 379, 359, 340, 322
        .word 304, 288, 272, 257, 243, 230, 217, 205
        .word 193, 182, 172, 162, 152, 143, 135, 127
        .word 119, 112, 106, 99, 93, 87, 82, 77
        .word 72, 68, 63, 59, 56, 52, 49, 45
        .word 42, 40, 37, 35, 32, 30, 28, 26
        .word 24, 23, 21, 20, 18, 17, 16, 15
        .word 14, 13, 12, 11, 10, 9, 9, 8
        .word 7, 7, 6, 6, 5, 5, 5, 4
        .word 4, 4, 3, 3, 3, 3, 2, 2
        .word 2, 2, 2, 2, 1, 1, 1, 1
