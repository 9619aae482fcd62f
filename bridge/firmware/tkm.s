; The novelty filter of one sensor (cs) for the Temporal Kohonen Map: the newest reading, leaky activities
; and traces. Records: {efficacy, w, activity (16 bits, 1/16384 of the kernel's peak), trace (16 bits, 1/64
; counts), unused}.
        .include "regs.inc"
        .include "ring.inc"
        .section .text
        .globl filter_tkm

filter_tkm:
        ldx #sample_adc
        ldab *cs
        abx
        ldaa 0,x
        staa *dith              ; the reading (until the learning dither is drawn)
        jsr records
        clr cu
1:      ldaa *dith              ; the kernel of |x - w| (16 bits; 0 from KERNEL_SPAN counts on)
        suba R_W,x
        bcc 2f
        nega
2:      ldy #0
        cmpa #KERNEL_SPAN
        bhs 11f
        ldy #EE_KERNEL
        tab
        aby
        aby
        ldy 0,y
11:     sty *acc+1
        ldaa R_A+1,x            ; a = floor(a gamma / 256) + K
        ldab EE_GAMMA
        mul
        staa *acc
        ldaa R_A,x
        ldab EE_GAMMA
        mul
        addb *acc
        adca #0
        addd *acc+1
        std R_A,x
        tst cu                  ; the winner: the largest activity, ties to the lower unit
        beq 3f
        cpd *best+1
        bls 4f
3:      std *best+1
        ldaa *cu
        staa *kwin
        stx *winp
4:      ldd R_T,x               ; the trace: tr = 64 (x - w) + sign(tr) floor(|tr| gamma / 256)
        bpl 5f
        coma
        comb
        addd #1
        bsr leak
        coma
        comb
        addd #1
        bra 6f
5:      bsr leak
6:      std *acc
        ldab *dith
        clra
        subb R_W,x
        sbca #0
        asld
        asld
        asld
        asld
        asld
        asld
        addd *acc
        std R_T,x
        ldab #REC
        abx
        inc cu
        ldaa *cu
        cmpa #UNITS
        bne 1b
        ldx *winp               ; vigilance: an input farther than it from the winner is new
        ldab EE_VIG
        beq 7f
        ldaa *dith
        suba R_W,x
        bcc 8f
        nega
8:      cmpa EE_VIG
        bls 7f
        ldaa #NEVER_FIRED
        jsr set_novelty
        bra 9f
7:      jsr twins_1
9:      jsr rng_next            ; learning: w += sign(tr) floor((floor(|tr| lr / 256) + dither / 4) / 64)
        staa *dith
        jsr first_moved
        jsr unit_record
10:     ldd R_T,x
        bpl 11f
        coma
        comb
        addd #1
        bsr scale
        std *acc
        ldab R_W,x              ; clamped at 0
        clra
        subd *acc
        bpl 13f
        clrb
        bra 13f
11:     bsr scale
        addb R_W,x              ; clamped at 255
        adca #0
        beq 13f
        ldab #255
13:     stab R_W,x
        next_unit

; leak: D = |tr|: D = floor(|tr| gamma / 256). Uses acc+2.
leak:
        psha
        ldaa EE_GAMMA
        mul
        staa *acc+2
        pula
        ldab EE_GAMMA
        mul
        addb *acc+2
        adca #0
        rts

; scale: D = |tr|: D = floor((floor(|tr| lr / 256) + dither / 4) / 64). Uses acc.
scale:
        psha
        ldaa EE_LR
        mul
        staa *acc+2
        pula
        ldab EE_LR
        mul
        addb *acc+2
        adca #0
        std *acc
        ldab *dith
        lsrb
        lsrb
        clra
        addd *acc
        lsrd
        lsrd
        lsrd
        lsrd
        lsrd
        lsrd
        rts
