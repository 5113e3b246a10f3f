/* Per-channel largest seq, handed out sorted (common/hil_seqlist.h). */
#include "common/hil_seqlist.h"

#include <string.h>

struct hil_seqlist {
    GHashTable *noted; /* channel -> int64_t seq */
    GPtrArray *names;  /* the last take, sorted (owned strings) */
    GArray *seqs;
};

hil_seqlist_t *hil_seqlist_create(void)
{
    hil_seqlist_t *l = g_new0(hil_seqlist_t, 1);
    l->noted = g_hash_table_new_full(g_str_hash, g_str_equal, g_free, g_free);
    l->names = g_ptr_array_new_with_free_func(g_free);
    l->seqs = g_array_new(FALSE, FALSE, sizeof(int64_t));
    return l;
}

void hil_seqlist_destroy(hil_seqlist_t *l)
{
    if (!l)
        return;
    g_hash_table_destroy(l->noted);
    g_ptr_array_free(l->names, TRUE);
    g_array_free(l->seqs, TRUE);
    g_free(l);
}

void hil_seqlist_add(hil_seqlist_t *l, const char *channel, int64_t seq)
{
    int64_t *prev = g_hash_table_lookup(l->noted, channel);
    if (!prev) {
        prev = g_new(int64_t, 1);
        *prev = seq;
        g_hash_table_insert(l->noted, g_strdup(channel), prev);
    } else if (seq > *prev) {
        *prev = seq;
    }
}

int hil_seqlist_len(const hil_seqlist_t *l) { return (int)g_hash_table_size(l->noted); }

static gint by_name(gconstpointer a, gconstpointer b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

int hil_seqlist_take(hil_seqlist_t *l, char *const **channels, const int64_t **seqs)
{
    g_ptr_array_set_size(l->names, 0);
    g_array_set_size(l->seqs, 0);
    GHashTableIter it;
    gpointer k, v;
    g_hash_table_iter_init(&it, l->noted);
    while (g_hash_table_iter_next(&it, &k, &v))
        g_ptr_array_add(l->names, g_strdup(k));
    g_ptr_array_sort(l->names, by_name);
    for (guint i = 0; i < l->names->len; i++)
        g_array_append_val(l->seqs, *(int64_t *)g_hash_table_lookup(l->noted, g_ptr_array_index(l->names, i)));
    g_hash_table_remove_all(l->noted);
    *channels = (char *const *)l->names->pdata;
    *seqs = (const int64_t *)(const void *)l->seqs->data;
    return (int)l->names->len;
}
