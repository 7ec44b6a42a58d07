# Makefile: the consumer built with pkg-config instead of CMake (docs/install.md):
#   make PKG_CONFIG_PATH=PREFIX/lib/pkgconfig       (not needed when dfq is installed in /usr)
# Links the shared libdfq, with the library's directory as the program's run-time path.
PKG_CONFIG ?= pkg-config
CFLAGS ?= -O2 -Wall -Wextra
# $(shell) does not see exported variables (GNU make before 4.4): PKG_CONFIG_PATH given explicitly.
PC := PKG_CONFIG_PATH="$(PKG_CONFIG_PATH)" $(PKG_CONFIG)
DFQ_CFLAGS := $(shell $(PC) --cflags dfq)
DFQ_LIBS := $(shell $(PC) --libs dfq)
DFQ_LIBDIR := $(shell $(PC) --variable=libdir dfq)
ifeq ($(DFQ_LIBS),)
$(error pkg-config finds no dfq: set PKG_CONFIG_PATH=PREFIX/lib/pkgconfig)
endif

dfq-consumer: consumer.c
	$(CC) -std=c11 $(CFLAGS) $(DFQ_CFLAGS) -o $@ consumer.c $(DFQ_LIBS) -Wl,-rpath,$(DFQ_LIBDIR)

clean:
	rm -f dfq-consumer
.PHONY: clean
