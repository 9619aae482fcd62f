; The receive path: bytes into frames, frames checked and dispatched (docs/protocol.md). rx_byte runs in
; the SCI interrupt, rx_timeout in the tick interrupt: interrupts never nest, so they share the frame.
        .include "regs.inc"
        .section .text
        .globl rx_byte, rx_timeout

; rx_byte: A = one byte from the line.
rx_byte:
        clr rx_idle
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

; rx_timeout: on the tick while a frame is half way in. After FRAME_TIMEOUT_MS ticks without a byte it is
; dropped (framing); the rest of it is skipped up to its delimiter.
rx_timeout:
        tst rx_drop
        bne 1f
        inc rx_idle             ; ms without a byte, held at 255
        bne 2f
        dec rx_idle
2:      ldaa rx_idle
        cmpa #FRAME_TIMEOUT_MS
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
        .if ONBOARD
        jsr crc_raw             ; a v2 frame, or a v1 one: the version is folded in last
        std crc_calc
        ldx #version_2
        jsr crc_fold
        bsr crc_is
        beq 5f
        ldd crc_calc
        ldx #version_1
        jsr crc_fold
        bsr crc_is
        bne 1f
        ldaa #1
        bra 6f
5:      ldaa #PROTOCOL_V2
6:      staa crc_calc+1         ; the frame's version, for its handler
        bra 2f
        .else
        jsr crc_frame
        bsr crc_is
        beq 2f
        .endif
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

; crc_is: Z set when D is the CRC the frame carries after its body (low byte first). Uses X.
crc_is:
        ldx #rxbuf-1
        pshb
        ldab body_len
        abx
        pulb
        cmpb 0,x
        bne 1f
        cmpa 1,x
1:      rts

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
        .if ONBOARD
        .byte T_STATE_REQ, 2
        .word on_state_req
        .byte T_STATE_WRITE, 2+WRITE_CHUNK
        .word on_state_write
        .endif
        .byte 0

on_hello_req:
        .if ONBOARD
        ldaa crc_calc+1         ; the host speaks this version from now on
        staa link_ver
        .endif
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

; on_config: key 1 sample_period_ms 10..1000, key 2 watchdog_ms 0 or 50..10000 (ConfigAck pending); the
; onboard image: v2 keys (config_v2). A CONFIG or a state request that comes while the main loop is still
; carrying out a CONFIG (P_JOB, at most about 40 ms) is dropped: the host, which waits for each answer,
; sends it again.
on_config:
        .if ONBOARD
        brset *pending #P_JOB 11f
        .endif
        ldaa rxbuf+3
        staa ack_key
        cmpa #1
        beq 1f
        cmpa #2
        beq 3f
        .if ONBOARD
        jmp config_v2           ; a key of protocol v2, or unknown
config_unknown:
        .endif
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
11:     rts

        .if ONBOARD
; config_v2: A = a CONFIG key that protocol v1 does not know, on a v2 link: the mode (3: 0 the host's, 1
; onboard with a valid parameter block), relearning (4: value $5A), a byte of the EEPROM parameter block
; (K_PARAM + n, n = 0..33). The main loop carries it out and answers (P_JOB); other keys are unknown.
config_v2:
        ldab link_ver
        cmpb #PROTOCOL_V2
        bne 9f
        ldx rxbuf+4             ; X = the value
        cmpa #K_MODE
        beq 1f
        cmpa #K_RELEARN
        beq 2f
        cmpa #K_PARAM
        blo 9f
        cmpa #K_PARAM+34
        bhs 9f
        cpx #0x00FF             ; a byte
        bra 3f
1:      cpx #1                  ; 0 or 1
        bra 3f
2:      cpx #RELEARN_VALUE
        bne 8f
3:      bhi 8f
        stx ack_val
        bset *pending #P_JOB
        rts
8:      ldab #2                 ; out of range: nothing changes; the value in force
        stab ack_res
        clrb
        cmpa #K_MODE
        bne 7f
        tst omode               ; the mode: 0 the host's, 1 onboard
        bmi 10f
        incb
        bra 10f
7:      cmpa #K_PARAM           ; a parameter: its byte in the EEPROM
        blo 10f
        suba #K_PARAM
        ldx #EEPROM
        tab
        abx
        ldab 0,x
10:     clra
        std ack_val
        bset *pending #P_ACK
        rts
9:      jmp config_unknown

; on_state_req: offset: STATE with STATE_CHUNK bytes of the learned state from it (STATE_ACK 1: out of range)
on_state_req:
        ldaa link_ver
        cmpa #PROTOCOL_V2
        bne unknown_v1
        brset *pending #P_JOB 9f
        ldd rxbuf+3
        std ack_val
        cpd #STATE_BYTES-STATE_CHUNK
        bhi 1f
        ldab #STATE_FRAME
        bra 2f
1:      ldab #1
2:      stab ack_res
        bset *pending #P_STATE
9:      rts

; on_state_write: offset, WRITE_CHUNK bytes into the learned state; only in host mode (STATE_ACK 0 done,
; 1 out of range, 3 the filters are running)
on_state_write:
        ldaa link_ver
        cmpa #PROTOCOL_V2
        bne unknown_v1
        brset *pending #P_JOB 9f
        ldd rxbuf+3
        std ack_val
        ldab #3
        tst omode
        bpl 2f
        ldd ack_val
        cpd #STATE_BYTES-WRITE_CHUNK
        bls 3f
        ldab #1
        bra 2f
3:      addd #state
        xgdy
        ldx #rxbuf+5
        ldab #WRITE_CHUNK
1:      ldaa 0,x
        staa 0,y
        inx
        iny
        decb
        bne 1b
2:      stab ack_res
        bset *pending #P_STATE
9:      rts

; a v2 message on a v1 link is as unknown as in protocol v1
unknown_v1:
        ldx #counters+C_UNKNOWN
        jmp count_rx_error
        .endif
