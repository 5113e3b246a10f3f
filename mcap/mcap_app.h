/* hil-mcap's process (mcap/main_mcap.c is its command line): a run
 * directory's or a log's events through the converter (mcap.h) into the
 * Foxglove SDK's MCAP writer, its Python package `foxglove-sdk` in
 * build/venv (deps/python.txt), which runs as a child process fed through a pipe
 * (mcap/mcap_writer.py gives the records). */
#pragma once

#include <glib.h>
#include <stdio.h>

#include "mcap/mcap.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct mcap_app_opts {
    const char *input;       /* a run directory (its log and config/) or an .lcmlog */
    const char *output;      /* the .mcap file */
    const char *compression; /* "zstd" (default), "lz4" or "none" */
    const char *python;      /* the interpreter with the foxglove-sdk package; NULL: mcap_app_python()'s */
} mcap_app_opts_t;

/* Exit codes of hil-mcap. */
#define MCAP_EXIT_OK 0
#define MCAP_EXIT_WRITER 1  /* the writer failed: the file is incomplete */
#define MCAP_EXIT_USAGE 2   /* bad command line, unreadable input or config */
#define MCAP_EXIT_DAMAGED 3 /* the log is damaged: the file holds what could be read, the offsets are on stderr */

/* Convert; prints what it wrote on stdout, problems on stderr. An exit code. */
int mcap_app_run(const mcap_app_opts_t *o);

/* The parts hil-foxglove shares (mcap/foxglove_app.h). */

/* Read what the scene needs from the run's config files under dir (NULL:
 * none); a file that is not there leaves its part out (said on stderr), a
 * file that is there and wrong is an error (-1, its message on stderr). */
int mcap_app_scene_load(const char *dir, mcap_scene_cfg_t *s);
/* The writer's interpreter: python, else $HIL_MCAP_PYTHON, else build/venv's. */
const char *mcap_app_python(const char *python);
/* Start mcap/mcap_writer.py under python with args (NULL-ended) and return
 * the pipe to its standard input (1 MiB buffered), or NULL (said on stderr
 * after "prog: "). */
FILE *mcap_app_writer_start(const char *prog, const char *python, const char *const *args, GPid *pid);
/* A sink writing the records into the writer's pipe. */
mcap_sink_t mcap_app_pipe_sink(FILE *pipe);
/* Send the end record (if ok), close the pipe and wait for the writer:
 * 0 it finished, -1 the pipe failed (or !ok), -2 it exited non-zero. */
int mcap_app_writer_end(FILE *pipe, GPid pid, int ok);

#ifdef __cplusplus
}
#endif
