; 68HC11 on-chip registers (block at $1000 after reset) and the bits the firmware uses.
        .equ PORTA,  0x1000
        .equ PORTB,  0x1004
        .equ CFORC,  0x100B
        .equ OC1M,   0x100C
        .equ OC1D,   0x100D
        .equ TCNT,   0x100E
        .equ TOC1,   0x1016
        .equ TOC2,   0x1018
        .equ TOC3,   0x101A
        .equ TOC4,   0x101C
        .equ TCTL1,  0x1020
        .equ TMSK1,  0x1022
        .equ TFLG1,  0x1023
        .equ TMSK2,  0x1024
        .equ BAUD,   0x102B
        .equ SCCR1,  0x102C
        .equ SCCR2,  0x102D
        .equ SCSR,   0x102E
        .equ SCDR,   0x102F
        .equ ADCTL,  0x1030
        .equ ADR1,   0x1031
        .equ OPTION, 0x1039
        .equ COPRST, 0x103A

; SCCR2
        .equ TIE,    0x80
        .equ RIE,    0x20
        .equ TE,     0x08
        .equ RE,     0x04
; SCSR
        .equ TDRE,   0x80
        .equ RDRF,   0x20
        .equ OR,     0x08
; TMSK1 / TFLG1 / CFORC
        .equ OC4F,   0x10
        .equ FOC2,   0x40
        .equ FOC3,   0x20
; OPTION: A/D powered up, COP timeout E/2^17 (65.5 ms at a 2 MHz E clock)
        .equ OPTION_INIT, 0x81
; motor pins: PA6 (OC2) left enable/PWM, PA5 (OC3) right enable/PWM,
; PB0 left reverse, PB1 right reverse (an A1 in expanded mode: DIR_PORT = PORTA, PA4 and PA3; README.md)
        .equ LEFT_EN,  0x40
        .equ RIGHT_EN, 0x20
        .equ DIR_PORT, PORTB
        .equ LEFT_REV, 0x01
        .equ RIGHT_REV, 0x02

; timing: 2 MHz E clock, timer prescaler 1
        .equ TICK_CYCLES, 2000          ; 1 ms
        .equ BAUD_9600, 0x30            ; SCP = 13, SCR = 1: 2 MHz / (16 * 13) = 9615 baud
        ; frame timeout: 2 x 35 bytes x 10 bits / 9600 baud = 72.9 ms, rounded up
        .equ FRAME_TIMEOUT_MS, 73
        .equ WATCHDOG_MAX_MS, 10000     ; the longest watchdog_ms CONFIG accepts

; protocol v1 (docs/protocol.md)
        .equ PROTOCOL_VERSION, 0x01
        .equ FIRMWARE_ID, 0x6811
        .equ SENSOR_COUNT, 4
        .equ MAX_ENCODED, 33
        .equ T_HELLO_REQ, 0x01
        .equ T_WHEELS, 0x02
        .equ T_STOP, 0x03
        .equ T_CONFIG, 0x04
        .equ T_STATUS_REQ, 0x05
        .equ T_HELLO, 0x81
        .equ T_SENSORS, 0x82
        .equ T_CONFIG_ACK, 0x83
        .equ T_STATUS, 0x84
; SENSORS flags
        .equ F_WATCHDOG, 0x01
        .equ F_RESET, 0x02
        .equ F_RX_ERROR, 0x04
        .equ F_OVERRUN, 0x08
; pending replies (bits of `pending`, sent highest first)
        .equ P_HELLO_RESET, 0x01
        .equ P_HELLO, 0x02
        .equ P_ACK, 0x04
        .equ P_STATUS, 0x08
        .equ P_SENSORS, 0x10
; offsets of the receive counters in `counters` (STATUS payload order)
        .equ C_CRC, 0
        .equ C_FRAMING, 2
        .equ C_OVERSIZE, 4
        .equ C_UNKNOWN, 6
        .equ C_OVERRUN, 8
        .equ C_TRIPS, 10
        .equ RX_RING_MASK, 0x0F
