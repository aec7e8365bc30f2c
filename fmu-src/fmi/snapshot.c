/* FMU state snapshots. Layout: header | FmuData | delay-line history.
 * The same bytes serve as fmi2FMUstate, its serialization and its copy. */
#include <string.h>
#include "fmu.h"

#define SNAPSHOT_MAGIC 0x53554d46u   /* "FMUS" */
#define SNAPSHOT_VERSION 1u

typedef struct {
    unsigned magic, version;
    char guid[FMU_GUID_LEN + 1];
    size_t data_bytes, delay_bytes;
} Header;

size_t fmu_snapshot_size(const FmuInstance *c)
{
    return sizeof(Header) + sizeof(FmuData) + delay_bytes(&c->delay);
}

void fmu_snapshot_write(const FmuInstance *c, char *buf)
{
    Header h;
    memset(&h, 0, sizeof h);
    h.magic = SNAPSHOT_MAGIC;
    h.version = SNAPSHOT_VERSION;
    fmu_guid(h.guid);
    h.data_bytes = sizeof(FmuData);
    h.delay_bytes = delay_bytes(&c->delay);
    memcpy(buf, &h, sizeof h);
    memcpy(buf + sizeof h, &c->d, sizeof c->d);
    delay_write(&c->delay, buf + sizeof h + sizeof c->d);
}

static bool known_mode(int mode)
{
    return mode == FMU_INSTANTIATED || mode == FMU_INIT || mode == FMU_STEP_DONE || mode == FMU_EVENT ||
           mode == FMU_CONT || mode == FMU_TERMINATED || mode == FMU_ERROR;
}

fmi2Status fmu_snapshot_read(FmuInstance *c, const char *buf, size_t size)
{
    Header h;
    char guid[FMU_GUID_LEN];
    FmuData d;
    if (!buf || size < sizeof h + sizeof d) return fmu_error(c, "FMU state: %zu bytes are too few", size);
    memcpy(&h, buf, sizeof h);
    fmu_guid(guid);
    if (h.magic != SNAPSHOT_MAGIC || h.version != SNAPSHOT_VERSION)
        return fmu_error(c, "FMU state: not an FMU state of this FMU (bad magic or version)");
    if (strncmp(h.guid, guid, FMU_GUID_LEN) != 0)
        return fmu_error(c, "FMU state: made by another FMU (GUID %.38s)", h.guid);
    if (h.data_bytes != sizeof d || size != sizeof h + sizeof d + h.delay_bytes)
        return fmu_error(c, "FMU state: size %zu does not match its header", size);
    memcpy(&d, buf + sizeof h, sizeof d);
    if (!known_mode(d.mode)) return fmu_error(c, "FMU state: invalid call-sequence state %d", d.mode);
    if (!delay_read(&c->delay, buf + sizeof h + sizeof d, h.delay_bytes))
        return fmu_error(c, "FMU state: malformed or too large delay history");
    c->d = d;
    return fmi2OK;
}
