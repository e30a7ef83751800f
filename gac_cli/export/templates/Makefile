# The gacx controller library (gac export of the task "@TASK@") and its example, without CMake.
#   make && ./example states.csv torques.csv
CC ?= cc
CFLAGS ?= -std=c99 -Wall -Wextra -Werror -O2 -ffp-contract=off
AR ?= ar

all: libgacx.a example

gacx.o: gacx.c gacx.h
	$(CC) $(CFLAGS) -fPIC -c gacx.c -o gacx.o

libgacx.a: gacx.o
	$(AR) rcs libgacx.a gacx.o

libgacx.so: gacx.o
	$(CC) -shared gacx.o -o libgacx.so -lm

example: example.c gacx.h libgacx.a
	$(CC) $(CFLAGS) example.c libgacx.a -lm -o example

clean:
	rm -f gacx.o libgacx.a libgacx.so example

.PHONY: all clean
