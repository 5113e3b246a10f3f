/* hil-mcap's process (mcap/main_mcap.c is its command line): a run
 * directory's or a log's events through the converter (mcap.h) into the
 * Foxglove SDK's MCAP writer, its Python package `foxglove-sdk` in
 * build/venv (deps/python.txt), which runs as a child process fed through a pipe
 * (mcap/mcap_writer.py gives the records). */
#pragma once

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mcap_app_opts {
    const char *input;       /* a run directory (its log and config/) or an .lcmlog */
    const char *output;      /* the .mcap file */
    const char *compression; /* "zstd" (default), "lz4" or "none" */
    const char *python;      /* the interpreter with the mcap package; NULL: build/venv's */
    const char *writer;      /* mcap_writer.py; NULL: the source tree's */
} mcap_app_opts_t;

/* Exit codes of hil-mcap. */
#define MCAP_EXIT_OK 0
#define MCAP_EXIT_WRITER 1  /* the writer failed: the file is incomplete */
#define MCAP_EXIT_USAGE 2   /* bad command line, unreadable input or config */
#define MCAP_EXIT_DAMAGED 3 /* the log is damaged: the file holds what could be read, the offsets are on stderr */

/* Convert; prints what it wrote on stdout, problems on stderr. An exit code. */
int mcap_app_run(const mcap_app_opts_t *o);

#ifdef __cplusplus
}
#endif
