; Every RAM variable of the firmware: 256 bytes at $0000-$00FF, stack included (see neotaxis.ld).
        .include "regs.inc"

        .section .data
        .globl period, wdog_ms
period:         .word 50                ; sample_period_ms in force
wdog_ms:        .word 500               ; watchdog_ms in force (0: off)

        .section .bss
        .globl ms, sample_left, sample_time, sample_adc, last_cmd_ms
        .globl flags, pending, cmd_seq, tx_seq, counters
        .globl rx_ring, rx_head, rx_tail, rxbuf, rx_len, rx_drop, rx_last_ms
        .globl txbuf, tx_ptr, tx_left, tx_n, crc_calc, crc_left, dec_end, body_len
        .globl ack_key, ack_val, ack_res
ms:             .skip 2                 ; free-running millisecond counter
sample_left:    .skip 2                 ; ms until the next sample
sample_time:    .skip 2                 ; time_ms of the latest sample
sample_adc:     .skip SENSOR_COUNT      ; its A/D readings, AN0 first
last_cmd_ms:    .skip 2                 ; ms at the last WHEELS or STOP (power-on: 0)
flags:          .skip 1                 ; SENSORS flags (F_*)
pending:        .skip 1                 ; replies waiting for the transmitter (P_*)
cmd_seq:        .skip 1                 ; seq of the last WHEELS or STOP applied
tx_seq:         .skip 1                 ; seq of the next frame sent
counters:       .skip 12                ; STATUS counters, big-endian u16, saturating
ack_key:        .skip 1                 ; the CONFIG_ACK waiting to be sent
ack_val:        .skip 2
ack_res:        .skip 1
rx_ring:        .skip RX_RING_MASK + 1  ; bytes from the SCI receive interrupt
rx_head:        .skip 1                 ; written by the interrupt
rx_tail:        .skip 1                 ; written by the main loop
rxbuf:          .skip MAX_ENCODED       ; the COBS-encoded frame being collected, decoded in place
rx_len:         .skip 1
rx_drop:        .skip 1                 ; nonzero: oversize, dropping until the next delimiter
rx_last_ms:     .skip 2                 ; ms at the last received byte (frame timeout)
body_len:       .skip 1
dec_end:        .skip 2
txbuf:          .skip 19                ; 00 | COBS(body of up to 16 bytes) | 00
tx_ptr:         .skip 2                 ; next byte for the transmit interrupt
tx_left:        .skip 1                 ; bytes still to send (0: transmitter free)
tx_n:           .skip 1
crc_calc:       .skip 2
crc_left:       .skip 1
