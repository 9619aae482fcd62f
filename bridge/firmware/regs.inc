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

; the onboard image (ONBOARD = 1, assembled with --defsym; the host image has ONBOARD = 0): the receive
; buffer holds host-to-robot frames only (at most 15 bytes encoded), so that the filters fit the RAM
        .if ONBOARD
        .equ RX_MAX, 16
        .else
        .equ RX_MAX, MAX_ENCODED
        .endif
; pending: a sample waits for the cycle (tick to main loop)
        .equ P_CYCLE, 0x20

; the onboard system (docs/onboard.md): EEPROM parameter block at $B600 (neotorch/onboard.py writes it)
        .equ EEPROM, 0xB600
        .equ EE_MAGIC, EEPROM+0         ; "N", then the layout version
        .equ EE_MODE, EEPROM+2          ; 1: onboard from reset, 0: host
        .equ EE_NET, EEPROM+3           ; 0 SOM, 1 K-means, 2 TKM
        .equ EE_SEED, EEPROM+4
        .equ EE_LR, EEPROM+6            ; learning rate x 256
        .equ EE_RADIUS, EEPROM+7
        .equ EE_VIG, EEPROM+8           ; vigilance, counts (0: off)
        .equ EE_RES, EEPROM+9           ; twins' resolution, counts (0: off)
        .equ EE_THR, EEPROM+10          ; boredom threshold, counts
        .equ EE_CONFIRM, EEPROM+11
        .equ EE_SPAN, EEPROM+12
        .equ EE_OPTS, EEPROM+13         ; bit 0 forgetting, bit 1 bypass
        .equ EE_HAB, EEPROM+14          ; winner: target, rate (Q0.16); recovery: the same at EE_HAB+3
        .equ EE_GAMMA, EEPROM+20        ; TKM leak x 256
        .equ EE_WARMUP, EEPROM+21
        .equ EE_SETTLE, EEPROM+23
        .equ EE_TURN, EEPROM+25         ; i16 per sensor, ms (+ counter-clockwise)
        .equ EE_SPEED, EEPROM+33
        .equ EE_KERNEL, EEPROM+64       ; TKM kernel, 16 bits for each distance below KERNEL_SPAN counts
        .equ KERNEL_SPAN, 224
        .equ PARAM_BYTES, 35
        .equ MAGIC, 0x4E
        .equ LAYOUT, 0x01
        .equ OPT_FORGET, 0x01
        .equ OPT_BYPASS, 0x02
        .equ NET_TKM, 2
; modes (omode)
        .equ M_READY, 0
        .equ M_TURN, 1
        .equ M_HOLD, 2
        .equ M_START, 3
        .equ M_HOST, 0x80
; filters: 12 units a sensor, each a record {efficacy, weights...} of REC bytes; TKM: {e, w, a.16, tr.16}
        .equ UNITS, 12
        .equ DIM, 6
        .equ REC, 7
        .equ R_E, 0
        .equ R_W, 1
        .equ R_A, 2
        .equ R_T, 4
        .equ SENSOR_RECS, UNITS*REC
        .equ NEVER_FIRED, 255
        .equ FIRED_MAX, 254
        .equ WEYL, 159

; protocol v2 (docs/protocol.md), onboard image: a v2 host is answered in v2, a v1 host in v1
        .equ PROTOCOL_V2, 0x02
        .equ FIRMWARE_ONBOARD, 0x6812
        .equ T_STATE_REQ, 0x07
        .equ T_STATE_WRITE, 0x08
        .equ T_STATE, 0x85
        .equ T_STATE_ACK, 0x86
        .equ T_TELEMETRY, 0x87
        .equ P_STATE, 0x40              ; a STATE or STATE_ACK reply waits (ack_res $80: STATE)
        .equ P_JOB, 0x80                ; a CONFIG the main loop carries out (EEPROM, relearning)
        .equ K_MODE, 3                  ; CONFIG keys of v2
        .equ K_RELEARN, 4
        .equ RELEARN_VALUE, 0x5A
        .equ K_PARAM, 0x40              ; 0x40 + n: byte n (0..33) of the EEPROM parameter block
        .equ STATE_BYTES, 384           ; the learned state (ram.s: decision .. recs)
        .equ STATE_CHUNK, 12            ; bytes of state per STATE frame
        .equ WRITE_CHUNK, 8             ; bytes of state per STATE_WRITE frame
        .equ STATE_FRAME, 0x80
        .equ PPROG, 0x103B
        .equ PP_BYTE_ERASE, 0x16        ; BYTE | ERASE | EELAT
        .equ PP_LATCH, 0x02             ; EELAT
        .equ PP_PULSE, 0x01             ; EEPGM
