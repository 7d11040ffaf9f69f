/* firmware-stm32: the image must stay in flash bank 1 (0x08000000 ..
 * 0x08040000 in dual-bank mode): the settings store erases and programs
 * pages of bank 2 while the current-loop interrupt keeps fetching code and
 * constants, which read-while-write allows only from the other bank
 * (src/store/mod.rs). This also keeps the image off the store's pages
 * (0x0807F000 .. 0x08080000). Added to the link by build.rs. */
ASSERT(__veneer_limit <= 0x08040000, "
ERROR(firmware-stm32): the image reaches flash bank 2, where the settings store writes");
ASSERT(LOADADDR(.data) + SIZEOF(.data) <= 0x08040000, "
ERROR(firmware-stm32): the image's .data reaches flash bank 2, where the settings store writes");
