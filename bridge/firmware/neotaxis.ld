/* 68HC711E9 in single-chip mode: 12 KB EPROM at $D000, vectors at $FFC0, registers at $1000.
   RAM: only $0000-$00FF is used (256 bytes, as on the A-series), stack included. */
OUTPUT_FORMAT("elf32-m68hc11")
OUTPUT_ARCH(m68hc11)
ENTRY(_start)

STACK_SIZE = 48;

MEMORY
{
  ram     (rwx) : ORIGIN = 0x0000, LENGTH = 0x0100
  eprom   (rx)  : ORIGIN = 0xD000, LENGTH = 0x2FC0
  vectors (r)   : ORIGIN = 0xFFC0, LENGTH = 0x0040
}

SECTIONS
{
  .text :
  {
    *(.text)
    *(.rodata)
  } > eprom

  .data :
  {
    __data_start = .;
    *(.data)
    __data_end = .;
  } > ram AT > eprom
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    __bss_start = .;
    *(.bss)
    __bss_end = .;
  } > ram

  .stack ORIGIN(ram) + LENGTH(ram) - STACK_SIZE (NOLOAD) :
  {
    __stack_start = .;
    . += STACK_SIZE;
    __stack_end = .;
  } > ram

  .vectors :
  {
    KEEP(*(.vectors))
  } > vectors

  /DISCARD/ : { *(.comment) }
}
