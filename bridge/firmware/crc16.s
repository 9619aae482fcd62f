; CRC-16/MCRF4XX (init $FFFF, reflected polynomial $8408, no final XOR), a byte at a time from a
; 512-byte table in EPROM (no RAM): crc = (crc >> 8) ^ T[(crc ^ byte) & $FF].
        .include "regs.inc"
        .section .text
        .globl crc_frame, crc_raw, crc_fold, version_1, version_2

; crc_frame: the frame CRC of B bytes at X (B >= 1) with the protocol version byte folded in (the onboard
; image: the link's version). Out: D = CRC (A high byte, B low byte). Uses X, Y (the count on the stack).
crc_frame:
        bsr crc_raw
        .if ONBOARD
        ldx #link_ver
        .else
        ldx #version_1
        .endif
; crc_fold: D = a CRC, X -> a version byte: D = the frame CRC with that version folded in. Uses Y.
crc_fold:
        eorb 0,x
        ldy #crc_table
        aby
        aby
        tab
        eorb 1,y
        ldaa 0,y
        rts

; crc_raw: the CRC of B bytes at X (B >= 1), no version folded in. Out: D. Uses X, Y.
crc_raw:
        pshb
        ldd #0xFFFF
1:      eorb 0,x                ; B = table index
        inx
        ldy #crc_table
        aby
        aby
        tab                     ; new low byte: old high byte ^ T[index] low byte
        eorb 1,y
        ldaa 0,y                ; new high byte: T[index] high byte
        tsy
        dec 0,y
        bne 1b
        ins
        rts

version_1:      .byte 1
version_2:      .byte 2

; T[n]: the CRC register n after eight reflected shifts, computed by the assembler
crc_table:
        .set n, 0
        .rept 256
        .set c, n
        .rept 8
        .set c, (c >> 1) ^ ((c & 1) * 0x8408)
        .endr
        .word c
        .set n, n + 1
        .endr
