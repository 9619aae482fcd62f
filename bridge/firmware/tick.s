; 1 ms tick on output compare 4: the millisecond clock, sampling, the frame timeout, the link watchdog,
; and (onboard) the end of a turn. About 75 E cycles, the interrupt's entry and exit included, when nothing is due.
        .include "regs.inc"
        .section .text
        .globl tick_isr

tick_isr:
        ldd TOC4
        addd #TICK_CYCLES
        std TOC4
        ldaa #OC4F
        staa TFLG1
        ldx *ms
        inx
        stx *ms
        ldx *sample_left
        dex
        stx *sample_left
        bne 1f
        ldx *period             ; sampling instant: time and the four A/D results
        stx *sample_left
        ldd *ms
        std *sample_time
        ldd ADR1
        std *sample_adc
        ldd ADR1+2
        std *sample_adc+2
        .if ONBOARD
        bset *pending #P_CYCLE  ; the main loop runs the sample cycle, then sends the frame
        .else
        bset *pending #P_SENSORS
        .endif
1:      ldaa *rx_len            ; a frame half way in: it may have timed out
        beq 5f
        jsr rx_timeout
5:
        .if ONBOARD
        ldaa *omode             ; onboard: no link watchdog; a turn's motors stop at its deadline
        bmi 4f
        cmpa #M_TURN
        bne 2f
        ldd *ms
        cpd *until
        bne 2f
        jsr motors_off
        bra 2f
4:
        .endif
        ldd *ms                 ; the age of the last WHEELS or STOP, held at WATCHDOG_MAX_MS (the longest
        subd *last_cmd_ms       ; watchdog_ms) so that the 16-bit difference never wraps: a watchdog turned
        cpd #WATCHDOG_MAX_MS    ; on after a long silence then trips at once, whatever the silence was
        blo 3f
        ldd *ms
        subd #WATCHDOG_MAX_MS
        std *last_cmd_ms
        ldd #WATCHDOG_MAX_MS
3:      ldx *wdog_ms            ; the link watchdog: off (0), tripped already, or not yet due
        beq 2f
        brset *flags #F_WATCHDOG 2f
        cpd *wdog_ms
        blo 2f
        jsr motors_off          ; no WHEELS or STOP for watchdog_ms
        bset *flags #F_WATCHDOG
        ldx #counters+C_TRIPS
        jsr count
2:      rti
