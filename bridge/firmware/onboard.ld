/* The onboard image: 68HC711E9 in single-chip mode, 12 KB EPROM at $D000, vectors at $FFC0, registers at $1000,
   all 512 bytes of RAM ($0000-$01FF), stack included, and the parameter block in the EEPROM at $B600. */
OUTPUT_FORMAT("elf32-m68hc11")
OUTPUT_ARCH(m68hc11)
ENTRY(_start)

STACK_SIZE = 24;

MEMORY
{
  ram     (rwx) : ORIGIN = 0x0000, LENGTH = 0x0200
  eprom   (rx)  : ORIGIN = 0xD000, LENGTH = 0x2FC0
  vectors (r)   : ORIGIN = 0xFFC0, LENGTH = 0x0040
  eeprom  (r)   : ORIGIN = 0xB600, LENGTH = 0x0200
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

  .eeprom :
  {
    KEEP(*(.eeprom))
  } > eeprom

  /DISCARD/ : { *(.comment) }
}
