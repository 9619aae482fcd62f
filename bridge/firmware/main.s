; Reset, peripheral set-up, the main loop (idle in WAI), and the interrupt vectors.
        .include "regs.inc"
        .section .text
        .globl _start

_start:
        lds #__stack_end-1      ; SP points at the next free byte
        ldaa #OPTION_INIT
        staa OPTION             ; within 64 cycles of reset: A/D power and the COP rate
        ldaa #BAUD_9600         ; SCI 9600 8N1, receive interrupt on: a byte that arrives during the set-up
        staa BAUD               ; waits in the receiver (the set-up takes under one byte time)
        clr SCCR1
        ldaa #(TE|RE|RIE)
        staa SCCR2
        ldx #__data_start       ; .data from its EPROM image
        ldy #__data_load
1:      cpx #__data_end
        beq 2f
        ldaa 0,y
        staa 0,x
        inx
        iny
        bra 1b
2:      ldx #__bss_start        ; .bss cleared, 8 bytes a pass, then the rest
        ldd #0
3:      cpx #__bss_end-8
        bhi 5f
        std 0,x
        std 2,x
        std 4,x
        std 6,x
        ldab #8
        abx
        clrb
        bra 3b
5:      cpx #__bss_end
        bhs 4f
        clr 0,x
        inx
        bra 5b
4:      ldaa #0x30              ; A/D: continuous scan of AN0-AN3 into ADR1-ADR4
        staa ADCTL
        clr PORTB               ; motors: forwards, enable pins low
        ldd #0
        std TOC1
        ldaa #(LEFT_EN|RIGHT_EN)
        staa OC1D
        clr OC1M
        ldaa #0xA0              ; OC2 and OC3 clear their pins on compare
        staa TCTL1
        ldaa #(FOC2|FOC3)
        staa CFORC
        ldd TCNT                ; the 1 ms tick
        addd #TICK_CYCLES
        std TOC4
        ldaa #OC4F
        staa TFLG1
        staa TMSK1
        ldx period
        stx sample_left
        ldaa #F_RESET
        staa flags
        ldaa #P_HELLO_RESET     ; the unasked HELLO after every reset
        staa pending
        .if ONBOARD
        ldaa #M_HOST            ; the host's until the filters are ready
        staa *omode
        ldaa #1                 ; protocol v1 until a v2 host says HELLO_REQ
        staa *link_ver
        .endif
        cli
        .if ONBOARD
        jsr onboard_reset       ; the filters' initial state and the starting mode (interrupts served)
        .endif

; The main loop runs once per interrupt: WAI stacks the context and sleeps until the next one. An idle
; pass (the 1 ms tick with nothing to do) is 9 instructions. Work that an interrupt queues just before
; the WAI waits at most one tick (1 ms). Received frames are handled in the SCI interrupt.
main_loop:
        ldaa #0x55              ; COP service
        staa COPRST
        ldaa #0xAA
        staa COPRST
        .if ONBOARD
        brclr *pending #P_JOB 1f
        jsr config_job          ; a CONFIG the interrupt left for the main loop
1:      brclr *pending #P_CYCLE 2f
        bclr *pending #P_CYCLE  ; a sample: the onboard system's cycle, then its frame
        jsr onboard_cycle
        bset *pending #P_SENSORS
        .endif
2:      ldaa pending            ; a reply waiting for the transmitter
        beq 3f
        jsr tx_kick
3:      wai
        bra main_loop

        .section .vectors, "a"
        .rept 11
        .word _start            ; $FFC0-$FFD5 reserved
        .endr
        .word sci_isr           ; $FFD6 SCI
        .word _start            ; $FFD8 SPI
        .word _start            ; $FFDA pulse accumulator input
        .word _start            ; $FFDC pulse accumulator overflow
        .word _start            ; $FFDE timer overflow
        .word _start            ; $FFE0 OC5
        .word tick_isr          ; $FFE2 OC4
        .word _start            ; $FFE4 OC3
        .word _start            ; $FFE6 OC2
        .word _start            ; $FFE8 OC1
        .word _start            ; $FFEA IC3
        .word _start            ; $FFEC IC2
        .word _start            ; $FFEE IC1
        .word _start            ; $FFF0 RTI
        .word _start            ; $FFF2 IRQ
        .word _start            ; $FFF4 XIRQ
        .word _start            ; $FFF6 SWI
        .word _start            ; $FFF8 illegal opcode
        .word _start            ; $FFFA COP failure
        .word _start            ; $FFFC clock monitor
        .word _start            ; $FFFE reset
