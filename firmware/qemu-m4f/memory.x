/* QEMU mps2-an386 (ARM MPS2 with the AN386 FPGA image, Cortex-M4F), as QEMU
 * 7.2 maps it (`info mtree`):
 *   0x00000000-0x003fffff  mps.ssram1   4 MiB  code; the vector table is at 0
 *   0x20000000-0x203fffff  mps.ssram23  4 MiB  data
 * QEMU's -kernel loads the ELF's segments at these addresses and boots from
 * the vector table at 0. For a real board, put its flash and SRAM here
 * (README.md, "Running on a real Cortex-M4F board"). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
