/* QEMU mps2-an386 (hw/arm/mps2.c, AN385/AN386 FPGA images):
 *   ZBT SSRAM1   4 MiB at 0x00000000  code; QEMU -kernel loads the ELF here
 *   ZBT SSRAM2/3 4 MiB at 0x20000000  data, bss and stack
 * The last 4 KiB of SSRAM1 hold the cell's config block (see src/config.rs).
 * The ELF puts nothing there, so the host can fill it with
 * `-device loader,file=cfg.bin,addr=0x003FF000`.
 */
MEMORY
{
  FLASH  : ORIGIN = 0x00000000, LENGTH = 0x003FF000
  CONFIG : ORIGIN = 0x003FF000, LENGTH = 0x00001000
  RAM    : ORIGIN = 0x20000000, LENGTH = 4M
}

/* The config block's address for the firmware (`extern static`). No output
 * section covers CONFIG: even a NOLOAD section gets a PT_LOAD program header
 * (zero file size), which QEMU registers as a ROM region, and the loader's
 * file at the same address is then refused as overlapping. */
_loopy_config = ORIGIN(CONFIG);
