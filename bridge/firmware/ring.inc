; next_unit: the end of a filter's learning loop over its ring of unit records. Advances the dither (a Weyl
; sequence) for the next unit, then goes to the next record that moves (round the ring: back to recp past the
; last) and loops to the caller's label 10, or on to habituate once every unit that moves has moved.
        .macro next_unit
        ldaa *dith              ; the next unit's dither (Weyl)
        adda #WEYL
        staa *dith
        jsr next_moved
        beq 14f
        ldab #REC               ; the next record round the ring
        abx
        tst cu
        bne 10b
        ldx *recp
        bra 10b
14:     jmp habituate
        .endm
