; CRC-16/MCRF4XX (init $FFFF, reflected polynomial $8408, no final XOR), bit by bit, table-free.
        .include "regs.inc"
        .section .text
        .globl crc_frame

; crc_frame: the frame CRC of B bytes at X (B >= 1), with the protocol version byte folded in.
; Out: D = CRC (A high byte, B low byte). Uses X, crc_left.
crc_frame:
        stab crc_left
        ldd #0xFFFF
1:      eorb 0,x
        inx
        bsr shift8
        dec crc_left
        bne 1b
        eorb #PROTOCOL_VERSION
        bra shift8

; eight reflected shifts of the CRC register D
shift8:
        .rept 8
        lsrd
        bcc 2f
        eora #0x84
        eorb #0x08
2:
        .endr
        rts
