; The onboard system's sample cycle (docs/onboard.md; the bit-exact reference is neotorch/onboard.py):
; the modes and the turn, each sensor's novelty filter (filter.s, tkm.s), the evidence and the comparator.
        .include "regs.inc"
        .section .text
        .globl onboard_reset, onboard_cycle, block_valid, relearn

; onboard_reset: the filters' power-on state from the EEPROM's seed, and the mode it starts in (host
; mode when the parameter block is not valid). Called once after reset, interrupts masked.
onboard_reset:
        ldaa #M_HOST
        staa *omode
        bsr block_valid
        bne relearn
        ldaa #M_START
        ldab EE_MODE
        bne 2f
        ldaa #M_HOST
2:      staa *omode
; relearn: the filters' initial state (the learned state forgotten): weights drawn from the EEPROM's seed
relearn:
        ldd EE_SEED             ; initial weights: the generator's first draws (sensor, unit, component)
        std *rng
        ldx #recs
        ldy #SENSOR_COUNT*UNITS
3:      ldaa #NEVER_FIRED
        staa R_E,x
        inx
        ldaa #DIM               ; the TKM has one weight, then its activity and trace (zero)
        ldab EE_NET
        cmpb #NET_TKM
        bne 4f
        ldaa #1
4:      staa *cu
5:      jsr rng_next
        staa 0,x
        inx
        dec cu
        bne 5b
        ldab EE_NET
        cmpb #NET_TKM
        bne 6f
        clr 0,x                 ; (R_A and R_T)
        clr 1,x
        clr 2,x
        clr 3,x
        ldab #REC-2
        abx
6:      dey
        bne 3b
        ldx #recent             ; no sensor has been novel (8 bytes), nor new (the 4 ages: 255)
        ldd #0x0008
7:      staa 0,x
        inx
        decb
        bne 7b
        ldd #0xFF04
8:      staa 0,x                ; (X -> age)
        inx
        decb
        bne 8b
        staa *decision
        clr phase
        rts

; block_valid: Z set when the EEPROM holds a parameter block: magic, layout, checksum. Uses A, B, X.
block_valid:
        ldx #EEPROM
        ldaa 0,x
        cmpa #MAGIC
        bne 9f
        ldaa 1,x
        cmpa #LAYOUT
        bne 9f
        clra
        ldab #PARAM_BYTES
1:      adda 0,x
        inx
        decb
        bne 1b
        tsta
9:      rts

; onboard_cycle: one sample (sample_time, sample_adc): modes, filters, comparator, turn.
onboard_cycle:
        ldaa *omode
        bmi 9f                  ; host mode: the host decides
        cmpa #M_START
        bne 1f
        jsr lag_fill            ; the first sample fills the lag vectors; hold still for the warm-up
        ldaa #M_HOLD
        staa *omode
        ldd sample_time
        addd EE_WARMUP
        std *until
1:      ldd sample_time         ; due: the sample is at or after the deadline (16-bit ms clock)
        subd *until
        bmi 3f
        ldaa *omode
        cmpa #M_TURN
        bne 2f
        sei                     ; a turn ends (its motors have stopped on the tick): hold for the settle
        jsr motors_off
        cli
        ldaa #M_HOLD
        staa *omode
        ldd sample_time
        addd EE_SETTLE
        std *until
        bra 3f
2:      cmpa #M_HOLD
        bne 3f
        clr omode               ; a hold ends: ready
3:      ldaa #0xFF
        staa *decision
        ldaa *omode
        cmpa #M_TURN
        beq 9f                  ; turning: the filters see nothing
        clr cs
4:      ldaa EE_NET
        cmpa #NET_TKM
        beq 5f
        jsr filter_lagged
        bra 6f
5:      jsr filter_tkm
6:      inc cs
        ldaa *cs
        cmpa #SENSOR_COUNT
        bne 4b
        ldaa *phase             ; the next sensor's turn to recover
        inca
        anda #SENSOR_COUNT-1
        staa *phase
        jsr comparator
        tst omode               ; a decision counts only when ready
        bne 9f
        staa *decision
        tsta
        bmi 9f
        jmp turn
9:      rts

; lag_fill: every slot of every lag vector holds the sample's reading.
lag_fill:
        ldx #lag
        ldy #sample_adc
        ldab #SENSOR_COUNT
1:      ldaa 0,y
        staa 0,x
        staa 1,x
        staa 2,x
        staa 3,x
        staa 4,x
        staa 5,x
        ldaa #DIM
        pshb
        tab
        abx
        pulb
        iny
        decb
        bne 1b
        rts

; comparator: the evidence of every sensor, then the decision. Out: A = the sensor, or $FF for none.
; acc: the best fresh candidate and its reading; best: the best candidate and its novelty; q: novel now.
comparator:
        ldaa #0xFF
        staa *acc
        staa *best
        clr cs
1:      ldab *cs
        ldx #nov
        abx
        ldaa 0,x
        staa *nmin
        ldx #age                ; age: samples since novel and new (novelty 255), held at 255
        abx
        cmpa #NEVER_FIRED
        bne 2f
        clr 0,x
        bra 3f
2:      inc 0,x
        bne 3f
        dec 0,x
3:      ldx #recent             ; the novel bits, newest in bit 0
        abx
        abx
        ldab EE_THR             ; C: novel (above the boredom threshold)
        subb *nmin
        rol 1,x
        rol 0,x
        ldaa 1,x
        bita #1
        bne 4f
        jmp 9f                  ; not novel now: no candidate
4:      ldy #span_masks         ; evidence: the novel bits among the last span
        ldab EE_SPAN
        aby
        aby
        ldd 0,x
        anda 0,y
        andb 1,y
        ldx #bit_counts
        abx
        ldab 0,x
        ldx #bit_counts
        pshb
        tab
        abx
        pulb
        addb 0,x                ; B = evidence
        cmpb EE_CONFIRM
        blo 9f                  ; not enough evidence: no candidate
        ldaa EE_OPTS            ; fresh: bypass on, and novel and new within the span
        bita #OPT_BYPASS
        beq 11f
        ldx #age
        ldab *cs
        abx
        ldaa 0,x
        cmpa EE_SPAN
        bhs 11f
        ldx #sample_adc         ; a fresh candidate: the strongest reading wins, ties to the lower sensor
        ldab *cs
        abx
        ldaa 0,x
        ldab *acc
        bmi 12f
        cmpa *acc+1
        bls 11f
12:     staa *acc+1
        ldaa *cs
        staa *acc
11:     ldaa *best              ; a candidate: the largest novelty wins, ties to the lower sensor
        bmi 13f
        ldaa *nmin
        cmpa *best+1
        bls 9f
13:     ldaa *nmin
        staa *best+1
        ldaa *cs
        staa *best
9:      inc cs
        ldaa *cs
        cmpa #SENSOR_COUNT
        beq 14f
        jmp 1b
14:     ldaa *acc               ; fresh candidates first
        bpl 15f
        ldaa *best
15:     rts

; span_masks[n]: the low n bits set (n = 0..16); bit_counts[v]: the set bits of v (0..255)
span_masks:
        .set n, 0
        .rept 17
        .word (1 << n) - 1
        .set n, n + 1
        .endr
bit_counts:
        .set v, 0
        .rept 256
        .byte (v & 1) + ((v >> 1) & 1) + ((v >> 2) & 1) + ((v >> 3) & 1) + ((v >> 4) & 1) + ((v >> 5) & 1) + ((v >> 6) & 1) + ((v >> 7) & 1)
        .set v, v + 1
        .endr

; turn: A = the sensor decided on. Its turn time from the EEPROM: 0 none; > 0 counter-clockwise.
turn:
        ldx #EE_TURN
        tab
        aslb
        abx
        ldd 0,x
        beq 9f
        sei
        bpl 1f
        coma                    ; clockwise: |turn|
        comb
        addd #1
        addd sample_time
        std *until
        ldaa EE_SPEED           ; left forwards, right backwards
        tab
        negb
        bra 2f
1:      addd sample_time
        std *until
        ldab EE_SPEED           ; left backwards, right forwards
        tba
        nega
2:      psha
        ldaa #M_TURN
        staa *omode
        pula
        pshb
        psha
        ldd *until              ; a deadline already passed cannot be timed: the next sample ends the turn
        subd ms
        pula
        pulb
        ble 3f
        jsr motors_set
3:      cli
9:      rts
