; The transmit path: the most urgent pending reply is built into txbuf and handed to the SCI interrupt.
        .include "regs.inc"
        .section .text
        .globl tx_kick

; tx_kick: when the transmitter is free, send one pending reply (reset HELLO, HELLO, CONFIG_ACK, STATUS,
; SENSORS, in that order).
tx_kick:
        tst tx_left
        bne 9f
        ldaa pending
        beq 9f
        ldx #txbuf+2            ; the body
        bita #P_HELLO_RESET
        beq 1f
        bclr *pending #P_HELLO_RESET
        ldab #1
        bra hello
1:      bita #P_HELLO
        beq 2f
        bclr *pending #P_HELLO
        clrb
        bra hello
2:      bita #P_ACK
        beq 3f
        bclr *pending #P_ACK
        bra ack
3:
        .if ONBOARD
        bita #P_STATE
        beq 5f
        bclr *pending #P_STATE
        jmp state_reply
5:
        .endif
        bita #P_STATUS
        beq 4f
        bclr *pending #P_STATUS
        bra status
4:      bita #P_SENSORS
        bne sensors
9:      rts

; HELLO: version, firmware_id, sensors, sample_period_ms, watchdog_ms, reason (in B)
hello:
        stab 10,x
        ldaa #T_HELLO
        staa 0,x
        .if ONBOARD
        ldaa link_ver           ; the version the host speaks (1 after reset)
        staa 2,x
        ldd #FIRMWARE_ONBOARD
        .else
        ldaa #PROTOCOL_VERSION
        staa 2,x
        ldd #FIRMWARE_ID
        .endif
        std 3,x
        ldaa #SENSOR_COUNT
        staa 5,x
        ldd period
        std 6,x
        ldd wdog_ms
        std 8,x
        ldab #11
        bra send

; CONFIG_ACK: key, value, result
ack:
        ldaa #T_CONFIG_ACK
        staa 0,x
        ldaa ack_key
        staa 2,x
        ldd ack_val
        std 3,x
        ldaa ack_res
        staa 5,x
        ldab #6
        bra send

; STATUS: the six counters
status:
        ldaa #T_STATUS
        staa 0,x
        ldy #counters
        ldab #12
1:      ldaa 0,y
        staa 2,x
        inx
        iny
        decb
        bne 1b
        ldx #txbuf+2
        ldab #14
        bra send

; SENSORS: time_ms, cmd_seq, flags, readings; RX_ERROR and OVERRUN are reported once (onboard, to a v2
; host: TELEMETRY instead)
sensors:
        sei
        bclr *pending #P_SENSORS
        .if ONBOARD
        ldaa link_ver
        cmpa #PROTOCOL_V2
        bne 1f
        tst omode
        bpl telemetry
1:
        .endif
        ldaa #T_SENSORS
        staa 0,x
        ldd sample_time
        std 2,x
        ldaa cmd_seq
        staa 4,x
        ldaa flags
        staa 5,x
        bclr *flags #(F_RX_ERROR|F_OVERRUN)
        ldd sample_adc
        std 6,x
        ldd sample_adc+2
        std 8,x
        ldab #10

; send: B = body length at txbuf+2 (type in place); adds seq and CRC, encodes, starts the interrupt.
; Runs with interrupts masked: the CRC scratch is shared with the receive path (SCI interrupt).
send:
        sei
        ldaa tx_seq
        staa txbuf+3
        inc tx_seq
        stab body_len
        ldx #txbuf+2
        jsr crc_frame
        std crc_calc
        ldab body_len
        ldx #txbuf+2
        abx
        ldaa crc_calc+1
        staa 0,x                ; CRC low byte first
        ldaa crc_calc
        staa 1,x
        ldab body_len
        addb #2
        jsr cobs_encode
        ldx #txbuf
        stx tx_ptr
        stab tx_left
        ldx #0x1000
        bset 0x2D,x #TIE        ; SCCR2: the transmit interrupt sends the frame
        cli
        rts

        .if ONBOARD
; TELEMETRY: time_ms, flags, readings, novelty and winner (bit 7: new) per sensor, and the decision + 1
; (bits 0-2, 0: none) with the mode (bits 4-5). Interrupts masked (from sensors).
telemetry:
        ldaa #T_TELEMETRY
        staa 0,x
        ldd *sample_time
        std 2,x
        ldaa *flags
        staa 4,x
        bclr *flags #(F_RX_ERROR|F_OVERRUN)
        ldd *sample_adc
        std 5,x
        ldd *sample_adc+2
        std 7,x
        ldd nov
        std 9,x
        ldd nov+2
        std 11,x
        ldy #nov
        ldab #SENSOR_COUNT
1:      ldaa SENSOR_COUNT,y     ; (win follows nov)
        pshb
        ldab 0,y
        incb                    ; novelty 255: new
        bne 2f
        oraa #0x80
2:      pulb
        staa 13,x
        inx
        iny
        decb
        bne 1b
        ldab *omode
        lslb
        lslb
        lslb
        lslb
        ldaa *decision
        inca
        aba
        staa 13,x
        ldab #18
        jmp send

; state_reply: STATE (ack_res $80): offset and STATE_CHUNK bytes of the learned state; otherwise
; STATE_ACK: offset, result
state_reply:
        ldd ack_val
        std 2,x
        ldaa ack_res
        cmpa #STATE_FRAME
        beq 1f
        staa 4,x
        ldaa #T_STATE_ACK
        staa 0,x
        ldab #5
        jmp send
1:      ldaa #T_STATE
        staa 0,x
        ldd ack_val
        addd #state
        xgdy
        ldab #STATE_CHUNK
2:      ldaa 0,y
        staa 4,x
        inx
        iny
        decb
        bne 2b
        ldab #4+STATE_CHUNK
        jmp send
        .endif
