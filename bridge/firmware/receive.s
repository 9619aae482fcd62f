; The receive path: bytes into frames, frames checked and dispatched (docs/protocol.md). rx_byte runs in
; the SCI interrupt, rx_timeout in the tick interrupt: interrupts never nest, so they share the frame.
        .include "regs.inc"
        .section .text
        .globl rx_byte, rx_timeout

; rx_byte: A = one byte from the line.
rx_byte:
        ldx ms
        stx rx_last_ms
        tsta
        bne 2f
        ldab rx_len             ; a delimiter: a frame ends here (empty frames are ignored)
        beq 1f
        tst rx_drop
        bne 1f
        bsr frame_in
1:      clr rx_len
        clr rx_drop
        rts
2:      tst rx_drop
        bne 4f
        ldab rx_len
        cmpb #RX_MAX
        blo 3f
        inc rx_drop             ; more than RX_MAX bytes between delimiters
        ldx #counters+C_OVERSIZE
        jmp count_rx_error
3:      ldx #rxbuf
        abx
        staa 0,x
        inc rx_len
4:      rts

; rx_timeout: a frame that stopped arriving half way is dropped (framing) after FRAME_TIMEOUT_MS without
; a byte; the rest of it is skipped up to its delimiter.
rx_timeout:
        tst rx_drop
        bne 1f
        ldaa rx_len
        beq 1f
        ldd ms
        subd rx_last_ms
        cpd #FRAME_TIMEOUT_MS
        blo 1f
        clr rx_len
        inc rx_drop
        ldx #counters+C_FRAMING
        jmp count_rx_error
1:      rts

; frame_in: B = encoded length of the frame collected in rxbuf (in the SCI interrupt).
frame_in:
        jsr cobs_decode
        bcs framing
        ldab rx_len
        decb                    ; body: type | seq | payload | crc_lo | crc_hi at rxbuf+1
        cmpb #4
        blo framing
        stab body_len
        subb #2
        ldx #rxbuf+1
        jsr crc_frame
        std crc_calc
        ldab body_len
        ldx #rxbuf-1
        abx                     ; X -> crc_lo
        ldaa 0,x
        cmpa crc_calc+1
        bne 1f
        ldaa 1,x
        cmpa crc_calc
        beq 2f
1:      ldx #counters+C_CRC
        jmp count_rx_error
2:      ldaa rxbuf+1            ; type
        ldab body_len
        subb #4                 ; payload length
        ldx #handlers
3:      cmpa 0,x
        beq 4f
        inx
        inx
        inx
        inx
        tst 0,x
        bne 3b
        ldx #counters+C_UNKNOWN
        jmp count_rx_error
4:      cmpb 1,x
        bne framing
        ldx 2,x
        jmp 0,x
framing:
        ldx #counters+C_FRAMING
        jmp count_rx_error

; handlers: type, payload length, routine; payload at rxbuf+3, seq at rxbuf+2
handlers:
        .byte T_HELLO_REQ, 0
        .word on_hello_req
        .byte T_WHEELS, 2
        .word on_wheels
        .byte T_STOP, 0
        .word on_stop
        .byte T_CONFIG, 3
        .word on_config
        .byte T_STATUS_REQ, 0
        .word on_status_req
        .byte 0

on_hello_req:
        bclr *flags #F_RESET
        bset *pending #P_HELLO
        rts

on_status_req:
        bset *pending #P_STATUS
        rts

on_wheels:
        ldaa rxbuf+3
        ldab rxbuf+4
        bra 1f
on_stop:
        clra
        clrb
1:
        .if ONBOARD
        tst omode               ; onboard: the chip drives the motors, the host's commands are only echoed
        bpl 2f
        .endif
        jsr motors_set
2:      ldx ms
        stx last_cmd_ms         ; feed the link watchdog
        ldaa rxbuf+2
        staa cmd_seq
        bclr *flags #F_WATCHDOG
        rts

; on_config: key 1 sample_period_ms 10..1000, key 2 watchdog_ms 0 or 50..10000 (ConfigAck pending)
on_config:
        ldaa rxbuf+3
        staa ack_key
        cmpa #1
        beq 1f
        cmpa #2
        beq 3f
        ldd #0                  ; unknown key: value 0, result 1
        std ack_val
        ldaa #1
        staa ack_res
        bra 9f
1:      ldd rxbuf+4
        cpd #10
        blo 8f
        cpd #1000
        bhi 8f
        subd period             ; the next instant: one new period after the last one, not in the past
        addd sample_left
        bgt 2f
        ldd #1
2:      std sample_left
        ldd rxbuf+4
        std period
        bra 7f
3:      ldd rxbuf+4
        beq 4f
        cpd #50
        blo 8f
        cpd #WATCHDOG_MAX_MS
        bhi 8f
4:      std wdog_ms             ; counted from the last WHEELS or STOP
        bra 7f
8:      ldab #2                 ; out of range: the old value stays
        stab ack_res
        ldab ack_key
        ldx #period
        cmpb #1
        beq 6f
        ldx #wdog_ms
6:      ldd 0,x
        std ack_val
        bra 9f
7:      std ack_val
        clr ack_res
9:      bset *pending #P_ACK
        rts
