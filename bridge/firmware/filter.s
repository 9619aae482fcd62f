; The novelty filter of one sensor (cs) for the SOM and K-means (lag vectors), and the steps the TKM
; shares (tkm.s): twins, habituation. Records: {efficacy, w0..w5}, 7 bytes a unit, 12 a sensor.
        .include "regs.inc"
        .include "ring.inc"
        .section .text
        .globl filter_lagged, twins_1, habituate, records, lag_vector

; sq c: B = |w_c - v_c|, D = its square (X -> record, Y -> lag vector)
        .macro sq c
        ldab R_W+\c,x
        subb \c,y
        bcc 71f
        negb
71:     tba
        mul
        .endm

; sqadd c: acc += (w_c - v_c)^2, 24 bits
        .macro sqadd c
        sq \c
        addd *acc+1
        std *acc+1
        bcc 72f
        inc acc
72:
        .endm

; twin c, out: branch to out unless |w_c(X) - w_c(Y)| <= resolution
        .macro twin c, out
        ldab R_W+\c,x
        subb R_W+\c,y
        bcc 73f
        negb
73:     cmpb EE_RES
        bhi \out
        .endm

; step c: w_c += sign(d) floor((|d| lr + dither) / 256), d = v_c - w_c (the unit's dither for every component)
        .macro step c
        ldaa \c,y
        suba R_W+\c,x
        beq 77f
        bcs 75f
        ldab EE_LR
        mul
        addb *dith
        adca #0
        adda R_W+\c,x
        bra 76f
75:     nega
        ldab EE_LR
        mul
        addb *dith
        adca #0
        staa *nmin
        ldaa R_W+\c,x
        suba *nmin
76:     staa R_W+\c,x
77:
        .endm

; beyond out: branch to out when the partial distance acc exceeds best
        .macro beyond out
        ldaa *acc
        cmpa *best
        bhi \out
        blo 74f
        ldd *acc+1
        cpd *best+1
        bhi \out
74:
        .endm

; unit_try u: unit u (X -> its record, advanced to the next) becomes the winner if its distance is below
; best, or equal to it with a lower index (kwin). Y -> the lag vector. The unit is abandoned as soon as its
; partial sum (after one and after three components) exceeds the best.
        .macro unit_try u
        ldaa #\u                ; (the last winner's distance is the best already)
        cmpa *cu
        beq 89f
        sq 0
        std *acc+1
        clr acc
        tst best                ; a best below 2^16: the first component alone may be beyond it
        bne 81f
        cpd *best+1
        bhi 89f
81:     sqadd 1
        sqadd 2
        beyond 89f
        sqadd 3
        sqadd 4
        sqadd 5
        ldaa *acc
        cmpa *best
        bhi 89f
        blo 82f
        ldd *acc+1
        cpd *best+1
        bhi 89f
        blo 82f
        ldaa #\u
        cmpa *kwin
        bhs 89f
82:     ldaa *acc
        staa *best
        ldd *acc+1
        std *best+1
        ldaa #\u
        staa *kwin
        stx *winp
89:     ldab #REC
        abx
        .endm

; records: X -> the first record of sensor cs (and recp). Uses D.
records:
        ldab *cs
        ldaa #SENSOR_RECS
        mul
        addd #recs
        std *recp
        xgdx
        rts

; lag_vector: Y -> the lag vector of sensor cs. Uses D.
lag_vector:
        ldab *cs
        ldaa #DIM
        mul
        addd #lag
        xgdy
        rts

filter_lagged:
        bsr lag_vector          ; the lag vector takes the sample's reading
        ldd 3,y
        std 4,y
        ldd 1,y
        std 2,y
        ldaa 0,y
        staa 1,y
        ldx #sample_adc
        ldab *cs
        abx
        ldaa 0,x
        staa 0,y
        bsr records             ; the winner: the smallest squared distance, ties to the lower unit.
        ldx #win                ; The last winner's distance bounds the others' from the start: a unit
        ldab *cs                ; is abandoned once its partial sum exceeds the best
        abx
        ldab 0,x
        stab *kwin
        stab *cu
        jsr unit_record
        stx *winp
        bsr distance
        ldaa *acc
        staa *best
        ldd *acc+1
        std *best+1
        ldx *recp
        .set u, 0
        .rept UNITS
        unit_try u
        .set u, u + 1
        .endr
        ldx *winp               ; vigilance: an input farther than it from the winner is new
        ldab EE_VIG
        beq 6f
        ldab #DIM
5:      ldaa R_W,x
        suba 0,y
        bcc 7f
        nega
7:      cmpa EE_VIG
        bhi 8f
        inx
        iny
        decb
        bne 5b
6:      jsr twins_6
        bra 9f
8:      ldaa #NEVER_FIRED
        jsr set_novelty
9:      bsr lag_vector
        jsr rng_next            ; learning: the winner and its ring neighbours move towards the input
        staa *dith
        jsr first_moved
        jsr unit_record
10:     step 0
        step 1
        step 2
        step 3
        step 4
        step 5
        next_unit

; distance: acc = the squared distance of the record at X from the lag vector at Y (24 bits)
distance:
        sq 0
        std *acc+1
        clr acc
        sqadd 1
        sqadd 2
        sqadd 3
        sqadd 4
        sqadd 5
        rts

; twins_6: novelty = the lowest efficacy among the winner's twins (Y -> winner), then set_novelty
twins_6:
        ldy *winp
        ldaa R_E,y
        staa *nmin
        ldab EE_RES
        beq 3f
        ldx *recp
        ldab #UNITS
        stab *q
1:      ldaa R_E,x              ; only a lower efficacy can change the merged novelty
        cmpa *nmin
        bhs 2f
        twin 0, 2f
        twin 1, 2f
        twin 2, 2f
        twin 3, 2f
        twin 4, 2f
        twin 5, 2f
        ldaa R_E,x
        staa *nmin
2:      ldab #REC
        abx
        dec q
        bne 1b
3:      ldaa *nmin
        jmp set_novelty

; twins_1: the same for one-component prototypes (the TKM)
twins_1:
        ldy *winp
        ldaa R_E,y
        staa *nmin
        ldab EE_RES
        beq 3f
        ldx *recp
        ldab #UNITS
        stab *q
1:      ldaa R_E,x
        cmpa *nmin
        bhs 2f
        twin 0, 2f
        ldaa R_E,x
        staa *nmin
2:      ldab #REC
        abx
        dec q
        bne 1b
3:      ldaa *nmin
        jmp set_novelty

; set_novelty: A = the sensor's novelty; stores it and the winner. Uses B, X.
        .globl set_novelty
set_novelty:
        ldx #nov
        ldab *cs
        abx
        staa 0,x
        ldx #win
        abx
        ldaa *kwin
        staa 0,x
        rts

; first_moved: cu = the first unit that learns, (winner - radius) mod 12; q = how many learn
        .globl first_moved, next_moved, unit_record
first_moved:
        ldaa *kwin
        suba EE_RADIUS
        bcc 1f
        adda #UNITS
1:      staa *cu
        ldaa EE_RADIUS
        asla
        inca
        staa *q
        rts

; next_moved: the next unit round the ring; Z set when all have learned
next_moved:
        ldaa *cu
        inca
        cmpa #UNITS
        bne 1f
        clra
1:      staa *cu
        dec q
        rts

; unit_record: X -> record cu of sensor cs. Uses D.
unit_record:
        ldab *cu
        ldaa #REC
        mul
        addd *recp
        xgdx
        rts

; habituate: the winner's synapse steps towards the habituation target (and stays at or below 254). With
; forgetting, the sensor whose turn it is (phase) also recovers every other fired synapse towards the
; recovery target, four cycles' worth at once (the rate in the EEPROM is the four-cycle step's); a synapse
; that never fired stays at 255. The dither of unit u is the cycle's byte + 159 u.
habituate:
        jsr rng_next
        staa *dith
        ldx *recp               ; every synapse of the sensor...
        ldab #UNITS
        ldaa *cs
        cmpa *phase
        bne 1f
        ldaa EE_OPTS
        bita #OPT_FORGET
        bne 2f
1:      ldaa *kwin              ; ...or the winner's alone, with its dither
        ldab #WEYL
        mul
        addb *dith
        stab *dith
        ldx *winp
        ldab #1
2:      stab *q
3:      ldaa R_E,x
        cpx *winp
        bne 4f
        ldy #EE_HAB             ; the winner
        bsr hstep
        cmpa #FIRED_MAX
        bls 5f
        ldaa #FIRED_MAX
        bra 5f
4:      cmpa #NEVER_FIRED       ; never fired, or at the recovery target: no change
        beq 6f
        cmpa EE_HAB+3
        beq 6f
        ldy #EE_HAB+3
        bsr hstep
5:      staa R_E,x
6:      ldaa *dith
        adda #WEYL
        staa *dith
        ldab #REC
        abx
        dec q
        bne 3b
        rts

; hstep: A = efficacy e, Y -> {target T, rate k (Q0.16)}: A = e + sign(T - e) floor((floor(|T - e| k / 256)
; + dither) / 256). Uses B, acc, nmin.
hstep:
        staa *acc
        ldab 0,y
        sba                     ; A = e - T, C: e < T (the step goes up)
        ldab #0
        bcc 1f
        nega
        incb
1:      stab *nmin
        staa *acc+1             ; |T - e|
        ldab 2,y
        mul
        staa *acc+2
        ldaa *acc+1
        ldab 1,y
        mul
        addb *acc+2
        adca #0                 ; D = floor(|T - e| k / 256)
        addb *dith
        adca #0                 ; A = the step
        tst nmin
        bne 2f
        nega
2:      adda *acc
        rts
