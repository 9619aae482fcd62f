; The CONFIGs of protocol v2 that take longer than an interrupt may: the SCI interrupt leaves them for the
; main loop (P_JOB, the key in ack_key, the value in ack_val), which carries them out and answers.
        .include "regs.inc"
        .section .text
        .globl config_job

; config_job: the mode (K_MODE: 0 the host's, the motors stopped and the link watchdog fed; 1 onboard, the
; filters starting again with their warm-up, if the EEPROM holds a parameter block), relearning (K_RELEARN),
; or a byte of the EEPROM's parameter block (K_PARAM + n): the byte is erased and programmed, then the
; block's checksum (10 ms each step, the main loop waiting); the CONFIG_ACK carries the byte read back
; (result 0, or 4 if it did not take).
config_job:
        bclr *pending #P_JOB
        ldaa ack_key
        cmpa #K_MODE
        bne 5f
        ldab ack_val+1
        beq 6f
        jsr block_valid
        bne 7f
        ldaa #M_START
        bra 8f
6:      ldx *ms                 ; the host has watchdog_ms to start commanding
        stx last_cmd_ms
        ldaa #M_HOST
8:      sei
        staa *omode
        jsr motors_off
        cli
        bra 3f
7:      ldaa #2                 ; no valid parameter block: the mode stays the host's
        staa ack_res
        clr ack_val+1
        bra 4f
5:      cmpa #K_RELEARN
        bne 1f
        jsr relearn             ; every filter forgets; onboard, the warm-up starts again
        tst omode
        bmi 3f
        ldaa #M_START
        staa *omode
        bra 3f
1:      bsr param_byte
        ldaa ack_val+1
        bsr eeprog_byte
        ldx #EEPROM             ; the checksum: minus the sum of bytes 0..PARAM_BYTES-2
        clra
        ldab #PARAM_BYTES-1
2:      suba 0,x
        inx
        decb
        bne 2b
        bsr eeprog_byte
        bsr param_byte
        ldab 0,x
        clra
        cpd ack_val
        bne 5f
        std ack_val
        bra 3f
5:      std ack_val
        ldaa #4
        staa ack_res
        bra 4f
3:      clr ack_res
4:      bset *pending #P_ACK
        rts

; param_byte: X -> the EEPROM byte of the CONFIG key ack_key (K_PARAM + n). Uses B.
param_byte:
        ldab ack_key
        subb #K_PARAM
        ldx #EEPROM
        abx
        rts

; eeprog_byte: the EEPROM byte at X becomes A: erased ($FF), then programmed (bits cleared). Uses B, acc.
eeprog_byte:
        cmpa 0,x
        beq 9f
        psha
        ldab #PP_BYTE_ERASE
        stab PPROG
        staa 0,x                ; the address to erase
        incb
        stab PPROG              ; the programming voltage on
        bsr wait_10ms
        clr PPROG
        pula
        cmpa #0xFF
        beq 9f
        ldab #PP_LATCH
        stab PPROG
        staa 0,x                ; the address and the data
        incb
        stab PPROG
        bsr wait_10ms
        clr PPROG
9:      rts

; wait_10ms: eleven ticks of the millisecond clock (at least 10 ms), the COP served. Uses A, acc.
wait_10ms:
        ldaa #11
        staa *acc
1:      ldaa *ms+1
        staa *acc+1
2:      ldaa #0x55
        staa COPRST
        ldaa #0xAA
        staa COPRST
        ldaa *ms+1
        cmpa *acc+1
        beq 2b
        dec acc
        bne 1b
        rts
