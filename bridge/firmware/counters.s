; Saturating 16-bit counters (STATUS) and the flags that go with them.
        .include "regs.inc"
        .section .text
        .globl count, count_rx_error, count_overrun

; count: the big-endian u16 at X goes up by one, stopping at $FFFF. Uses D.
count:
        ldd 0,x
        addd #1
        bcs 1f
        std 0,x
1:      rts

; count_rx_error: a dropped frame; X -> its counter. Sets RX_ERROR for the next SENSORS frame.
count_rx_error:
        bsr count
        bset *flags #F_RX_ERROR
        rts

; count_overrun: a received byte was lost. Sets OVERRUN for the next SENSORS frame. Uses D, X.
count_overrun:
        ldx #counters+C_OVERRUN
        bsr count
        bset *flags #F_OVERRUN
        rts
