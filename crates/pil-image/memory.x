/* QEMU's mps2-an386 (ARM MPS2 with the AN386 Cortex-M4 FPGA image):
   4 MiB of SSRAM for code at 0, 4 MiB for data at 0x2000_0000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
