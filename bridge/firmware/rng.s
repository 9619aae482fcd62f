; The 16-bit xorshift generator (x ^= x << 7; x ^= x >> 9; x ^= x << 8; period 65535): the dither of the
; fixed-point steps and the initial weights (neotorch/onboard.py, xorshift16).
        .include "regs.inc"
        .section .text
        .globl rng_next

; rng_next: one step of rng; A = the high byte of the new state. Uses B. 46 cycles with the JSR.
rng_next:
        ldd *rng
        lsrd                    ; B = high byte of x << 7, C = its low byte's top bit
        ldaa #0                 ; (keeps C)
        rora                    ; A = low byte of x << 7
        eora *rng+1
        eorb *rng               ; x ^= x << 7: B = high, A = low
        stab *rng
        lsrb
        stab *rng+1
        eora *rng+1             ; x ^= x >> 9: low ^= high >> 1
        staa *rng+1
        eora *rng               ; x ^= x << 8: high ^= low
        staa *rng
        rts
