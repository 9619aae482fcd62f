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
3:      bita #P_STATUS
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
        ldaa #PROTOCOL_VERSION
        staa 2,x
        ldd #FIRMWARE_ID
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

; SENSORS: time_ms, cmd_seq, flags, readings; RX_ERROR and OVERRUN are reported once
sensors:
        sei
        bclr *pending #P_SENSORS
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
