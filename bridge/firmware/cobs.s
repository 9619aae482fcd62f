; COBS framing in place: encode the transmit buffer, decode the receive buffer.
        .include "regs.inc"
        .section .text
        .globl cobs_encode, cobs_decode

; cobs_encode: the body of B bytes (1..16) at txbuf+2 becomes the frame 00 | COBS(body) | 00 at txbuf.
; Walking backwards, every zero byte (and the code byte at txbuf+1) is replaced by the distance to the
; next zero or to the end. Out: B = frame length (B + 3). Uses A, X.
cobs_encode:
        ldx #txbuf+1
        abx                     ; X -> the last body byte
        clr 1,x                 ; closing delimiter
        clr txbuf+1             ; the first code byte stands for a zero before the body
        clr txbuf               ; opening delimiter
        ldaa #1
1:      tst 0,x
        bne 2f
        staa 0,x
        clra
2:      inca
        dex
        cpx #txbuf
        bne 1b
        addb #3
        rts

; cobs_decode: the B (1..33) encoded bytes at rxbuf are decoded in place; the body is rxbuf+1 .. rxbuf+B-1.
; Out: carry set when the encoding is invalid (a code runs past the end). Uses A, B, X.
cobs_decode:
        tba                     ; A = bytes from X to the end
        ldx #rxbuf
        ldab 0,x
1:      sba                     ; skip the code's run: it must end on a code byte or on the end
        bcs 2f
        beq 3f
        abx                     ; X -> the next code byte
        ldab 0,x
        clr 0,x                 ; a code byte inside the frame stood for a zero
        bra 1b
2:      sec
        rts
3:      clc
        rts
