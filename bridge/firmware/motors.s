; Wheel speeds to motor outputs: PWM on PA6 (left) and PA5 (right) in hardware, direction on PB0/PB1 (DIR_PORT).
; OC1 sets both enable pins at TCNT = TOC1 = 0; OC2 (left) and OC3 (right) clear them at TCNT = duty,
; so each pin is high for duty/65536 of the 32.768 ms timer period (30.5 Hz PWM), with no interrupts.
        .include "regs.inc"
        .section .text
        .globl motors_set, motors_off

; motors_set: A = left speed, B = right speed (i8, value/127 of full speed; -128 is -127).
; Call with interrupts masked. Uses A, B, X, Y.
motors_set:
        pshb
        ldx #left_wheel
        bsr motor
        pula
        ldx #right_wheel
        bra motor

motors_off:
        clra
        clrb
        bra motors_set

; motor: A = speed, X -> wheel {toc: u16, enable pin: u8, force bit: u8, reverse bit: u8}
motor:
        ldab DIR_PORT
        orab 4,x
        tsta
        bpl 1f
        nega
        bpl 2f
        ldaa #0x7F              ; -128 is treated as -127
        bra 2f
1:      eorb 4,x                ; forwards: reverse bit off
2:      stab DIR_PORT
        tsta
        beq 3f
        ldab #129
        mul
        asld
        asld                    ; D = |speed| * 516 = duty in 1/65536 of the period
        ldy 0,x
        std 0,y
        ldaa OC1M
        oraa 2,x                ; OC1 sets the enable pin every period
        staa OC1M
        rts
3:      ldaa OC1M
        oraa 2,x
        eora 2,x                ; OC1 no longer sets the enable pin
        staa OC1M
        ldaa 3,x
        staa CFORC              ; force the clear-on-compare action: the pin goes low now
        rts

left_wheel:     .word TOC2
                .byte LEFT_EN, FOC2, LEFT_REV
right_wheel:    .word TOC3
                .byte RIGHT_EN, FOC3, RIGHT_REV
