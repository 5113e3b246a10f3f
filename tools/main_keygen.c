/* hil-keygen: make the key file of an authenticated set (common/hil_auth.h,
 * docs/OPERATIONS.md "Authenticated buses").
 *
 *   hil-keygen PATH [--check]
 *
 * Writes 32 random bytes (libsodium's randombytes) as 64 hexadecimal digits
 * and a newline to PATH, mode 0600, and never overwrites a file. --check
 * instead reads PATH as every process of the set would (mode, format) and
 * says whether it is a usable key. Exit: 0; 1 the file cannot be made or is
 * not a usable key; 2 bad command line. */
#include <glib.h>
#include <stdio.h>

#include "common/hil_auth.h"

int main(int argc, char **argv)
{
    gboolean check = FALSE;
    GOptionEntry entries[] = {
        {"check", 'c', 0, G_OPTION_ARG_NONE, &check, "Check PATH as a set's processes would; write nothing", NULL},
        {NULL, 0, 0, 0, NULL, NULL, NULL},
    };
    g_autoptr(GOptionContext) ctx = g_option_context_new("PATH - make the key file of an authenticated set");
    g_option_context_set_description(
        ctx, "The key file holds 64 hexadecimal digits (32 key bytes) and a newline, mode 0600; hil-keygen never\n"
             "overwrites a file. Name it in the set ([set] key_file, relative to the set file) or give it to\n"
             "hil-launch --key-file; copy it (scp -p, mode kept) to every host of a multi-host set.\n"
             "Exit: 0; 1 the file cannot be made, or (--check) is not a usable key; 2 bad command line.\n");
    g_option_context_add_main_entries(ctx, entries, NULL);
    g_autoptr(GError) err = NULL;
    if (!g_option_context_parse(ctx, &argc, &argv, &err) || argc != 2) {
        fprintf(stderr, "hil-keygen: %s\n", err ? err->message : "expected one PATH (see --help)");
        return 2;
    }
    if (check) {
        hil_auth_key_t *key = hil_auth_key_load(argv[1], &err);
        if (!key) {
            fprintf(stderr, "hil-keygen: %s\n", err->message);
            return 1;
        }
        hil_auth_key_destroy(key);
        printf("hil-keygen: %s: a usable key\n", argv[1]);
        return 0;
    }
    if (hil_auth_keygen(argv[1], &err) != 0) {
        fprintf(stderr, "hil-keygen: %s\n", err->message);
        return 1;
    }
    printf("hil-keygen: wrote %s (mode 0600)\n", argv[1]);
    return 0;
}
