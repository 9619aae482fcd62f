; SCI interrupt: each received byte goes straight into the frame being collected (rx_byte, which checks
; and dispatches a whole frame at its closing delimiter, a few hundred cycles), transmit bytes come from
; txbuf. Never blocks: a frame is handled well within one byte time (2080 cycles at 9600 baud).
        .include "regs.inc"
        .section .text
        .globl sci_isr

sci_isr:
        ldaa SCSR
        bita #(RDRF|OR)
        beq 3f
        bita #OR
        beq 1f
        jsr count_overrun       ; the SCI lost a byte
1:      ldaa SCDR               ; SCSR then SCDR: clears RDRF and OR
        jsr rx_byte
3:      ldaa SCCR2
        bita #TIE
        beq 4f
        ldaa SCSR
        bita #TDRE
        beq 4f
        ldx tx_ptr
        ldaa 0,x
        staa SCDR
        inx
        stx tx_ptr
        dec tx_left
        bne 4f
        ldx #0x1000
        bclr 0x2D,x #TIE        ; SCCR2: frame sent, transmit interrupt off
4:      rti
