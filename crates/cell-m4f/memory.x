/* QEMU mps2-an386 (hw/arm/mps2.c, AN385/AN386 FPGA images):
 *   ZBT SSRAM1   4 MiB at 0x00000000  code; QEMU -kernel loads the ELF here
 *   ZBT SSRAM2/3 4 MiB at 0x20000000  data, bss and stack
 * The last 4 KiB of SSRAM1 hold the cell's config block (see src/config.rs):
 * a NOLOAD section, so the ELF puts no bytes there and the host can fill it
 * with `-device loader,file=cfg.bin,addr=0x003FF000` without an overlap.
 */
MEMORY
{
  FLASH  : ORIGIN = 0x00000000, LENGTH = 0x003FF000
  CONFIG : ORIGIN = 0x003FF000, LENGTH = 0x00001000
  RAM    : ORIGIN = 0x20000000, LENGTH = 4M
}

SECTIONS
{
  .loopy_config (NOLOAD) : ALIGN(4)
  {
    KEEP(*(.loopy_config .loopy_config.*));
  } > CONFIG
} INSERT AFTER .uninit;
