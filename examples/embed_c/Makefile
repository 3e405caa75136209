# Build and run the embedding example against the committed generated code.
#   make            build ./embed (or $(BUILD)/embed)
#   make run        build and print t, x, v, U every 10 ms
GENERATED ?= ../../generated/ehspcs
BUILD ?= .
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic

# the library and the runtime it calls (ehspcs_rt*.c), all copied into the generated folder
SOURCES = $(GENERATED)/ehspcs.c $(GENERATED)/ehspcs_rt.c $(GENERATED)/ehspcs_rt_lu.c $(GENERATED)/ehspcs_rt_radau.c

$(BUILD)/embed: main.c $(SOURCES) $(GENERATED)/ehspcs.h
	$(CC) $(CFLAGS) -I$(GENERATED) main.c $(SOURCES) -o $@ -lm

run: $(BUILD)/embed
	$(BUILD)/embed

clean:
	rm -f $(BUILD)/embed

.PHONY: run clean
