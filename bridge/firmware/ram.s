; Every RAM variable of the firmware, stack included (see neotaxis.ld and onboard.ld): the host image uses
; $0000-$00FF (256 bytes, as on the A-series), the onboard image all 512 bytes of the E9.
        .include "regs.inc"

        .section .data
        .globl period, wdog_ms
period:         .word 50                ; sample_period_ms in force
wdog_ms:        .word 500               ; watchdog_ms in force (0: off)

        .section .bss
        .globl ms, sample_left, sample_time, sample_adc, last_cmd_ms
        .globl flags, pending, cmd_seq, tx_seq, counters
        .globl rxbuf, rx_len, rx_drop, rx_idle
        .globl txbuf, tx_ptr, tx_left, crc_calc, body_len
        .globl ack_key, ack_val, ack_res
ms:             .skip 2                 ; free-running millisecond counter
sample_left:    .skip 2                 ; ms until the next sample
sample_time:    .skip 2                 ; time_ms of the latest sample
sample_adc:     .skip SENSOR_COUNT      ; its A/D readings, AN0 first
last_cmd_ms:    .skip 2                 ; ms at the last WHEELS or STOP (power-on: 0)
flags:          .skip 1                 ; SENSORS flags (F_*)
pending:        .skip 1                 ; replies waiting for the transmitter (P_*), and P_CYCLE
cmd_seq:        .skip 1                 ; seq of the last WHEELS or STOP applied
tx_seq:         .skip 1                 ; seq of the next frame sent
counters:       .skip 12                ; STATUS counters, big-endian u16, saturating
ack_key:        .skip 1                 ; the CONFIG_ACK waiting to be sent
ack_val:        .skip 2
ack_res:        .skip 1
rxbuf:          .skip RX_MAX            ; the COBS-encoded frame being collected (by the SCI interrupt)
rx_len:         .skip 1
rx_drop:        .skip 1                 ; nonzero: oversize, dropping until the next delimiter
rx_idle:        .skip 1                 ; ms since the last received byte, held at 255 (frame timeout)
; scratch of the frame paths: the receive path runs in the SCI interrupt, the transmit path (send) with
; interrupts masked, so the two never overlap
body_len:       .skip 1                 ; body length of a received frame; length of one being sent
crc_calc:       .skip 2
        .if ONBOARD
txbuf:          .skip 23                ; 00 | COBS(body of up to 20 bytes: TELEMETRY) | 00
        .else
txbuf:          .skip 19                ; 00 | COBS(body of up to 16 bytes) | 00
        .endif
tx_ptr:         .skip 2                 ; next byte for the transmit interrupt
tx_left:        .skip 1                 ; bytes still to send (0: transmitter free)

        .if ONBOARD
; the onboard system (onboard.s, filter.s, tkm.s): direct-page scalars first, then the arrays
        .globl omode, link_ver, decision, until, rng, phase, state
        .globl cs, acc, best, kwin, cu, dith, nmin, q, recp, winp
        .globl lag, nov, win, recent, age, recs
omode:          .skip 1                 ; M_READY, M_TURN, M_HOLD, M_START, or M_HOST (the host decides)
link_ver:       .skip 1                 ; the protocol version of the host's last HELLO_REQ (1 after reset)
until:          .skip 2                 ; ms deadline of the current turn or hold
; scratch of the sample cycle (main loop only)
cs:             .skip 1                 ; the sensor being filtered
acc:            .skip 3                 ; a squared distance, 24 bits (TKM: an activity)
best:           .skip 3                 ; the best so far
kwin:           .skip 1                 ; the winning unit
cu:             .skip 1                 ; unit counter
dith:           .skip 1                 ; the dither byte of the element being stepped
nmin:           .skip 1                 ; the novelty being merged over the twins
q:              .skip 1                 ; multiply scratch
recp:           .skip 2                 ; -> the sensor's first unit record
winp:           .skip 2                 ; -> the winner's record
; the learned state and the comparator's memory: STATE_BYTES from state, read and written by the host
state:
decision:       .skip 1                 ; the sensor acted on at the last sample ($FF: none)
rng:            .skip 2                 ; the xorshift16 generator (dither and initial weights)
phase:          .skip 1                 ; the sensor whose synapses recover in this cycle (0..3)
lag:            .skip SENSOR_COUNT*DIM  ; lag vectors, newest reading first
nov:            .skip SENSOR_COUNT      ; novelty per sensor at the last sample (255: new)
win:            .skip SENSOR_COUNT      ; winner per sensor at the last sample
recent:         .skip SENSOR_COUNT*2    ; novel bits of the last 16 samples per sensor, newest in bit 0
age:            .skip SENSOR_COUNT      ; samples since the sensor was last novel and new (held at 255)
recs:           .skip SENSOR_COUNT*SENSOR_RECS  ; unit records {efficacy, weights}, sensor by sensor
        .endif
