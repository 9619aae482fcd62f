; SCI interrupt: received bytes into a 16-byte ring, transmit bytes from txbuf. Never blocks.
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
        ldab rx_head
        ldx #rx_ring
        abx
        staa 0,x
        incb
        andb #RX_RING_MASK
        cmpb rx_tail
        bne 2f
        jsr count_overrun       ; ring full: this byte is lost
        bra 3f
2:      stab rx_head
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
