/* The FMI faces' shared part (face_common.h). */
#include "face_common.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SERIAL_FORMAT 1

typedef struct {
    char magic[8];
    uint32_t format;
    uint32_t payload_size;
    char guid[64];
} SerialHeader;

static size_t snapshot_bytes(void) { return sizeof(FaceState) + component_state_size(); }

void face_reset(FaceState* face, ComponentState* component)
{
    memset(face, 0, sizeof *face);
    memcpy(face->values, PORT_START, sizeof face->values);
    memset(component, 0, component_state_size());
}

int face_check_ranges(const double* values, char* why, size_t why_size)
{
    for (unsigned vr = 0; vr < N_VARIABLES; ++vr)
        if (PORT_CAUSALITY[vr] == 'p' && PORT_RANGE[vr][0] != '\0'
            && !(values[vr] >= PORT_MIN[vr] && values[vr] <= PORT_MAX[vr])) {
            snprintf(why, why_size, "%s = %g is outside its physical range %s", PORT_NAME[vr], values[vr],
                     PORT_RANGE[vr]);
            return -1;
        }
    return 0;
}

int face_live_value(const FaceState* face, const ComponentState* component, unsigned vr, double* value,
                    char* why, size_t why_size)
{
    if (face->failed) {
        *value = NAN;
        snprintf(why, why_size, "%s", face->failure);
        return -1;
    }
    if (face->built) {
        *value = component_live_output(component, face->values, face->time, vr);
        return 0;
    }
    /* FMI lets a host read outputs in initialisation mode: answer from a provisional
     * build from the parameters as set so far (the real one is made on exit) */
    ComponentState* provisional = calloc(1, component_state_size());
    char reason[REASON_SIZE];
    int status = 0;
    if (provisional == NULL) {
        snprintf(why, why_size, "out of memory");
        return -1;
    }
    if (component_build(provisional, face->values, reason, sizeof reason) != 0) {
        *value = NAN;
        snprintf(why, why_size, "reading %s: %s", PORT_NAME[vr], reason);
        status = -1;
    } else {
        *value = component_live_output(provisional, face->values, face->time, vr);
    }
    free(provisional);
    return status;
}

Snapshot* face_snapshot_new(void)
{
    Snapshot* snapshot = calloc(1, sizeof *snapshot);
    if (snapshot == NULL) return NULL;
    snapshot->component = calloc(1, component_state_size());
    if (snapshot->component == NULL) {
        free(snapshot);
        return NULL;
    }
    return snapshot;
}

void face_snapshot_free(Snapshot* snapshot)
{
    if (snapshot == NULL) return;
    free(snapshot->component);
    free(snapshot);
}

void face_snapshot_take(Snapshot* snapshot, const FaceState* face, const ComponentState* component)
{
    snapshot->face = *face;
    memcpy(snapshot->component, component, component_state_size());
}

void face_snapshot_put(const Snapshot* snapshot, FaceState* face, ComponentState* component)
{
    *face = snapshot->face;
    memcpy(component, snapshot->component, component_state_size());
}

size_t face_serialized_size(void) { return sizeof(SerialHeader) + snapshot_bytes(); }

int face_serialize(const Snapshot* snapshot, const char* magic, unsigned char* bytes, size_t size, char* why,
                   size_t why_size)
{
    SerialHeader header = {{0}, SERIAL_FORMAT, (uint32_t)snapshot_bytes(), {0}};
    if (size < face_serialized_size()) {
        snprintf(why, why_size, "buffer of %zu bytes, %zu needed", size, face_serialized_size());
        return -1;
    }
    memcpy(header.magic, magic, 8);
    snprintf(header.guid, sizeof header.guid, "%s", MODEL_GUID);
    memcpy(bytes, &header, sizeof header);
    memcpy(bytes + sizeof header, &snapshot->face, sizeof(FaceState));
    memcpy(bytes + sizeof header + sizeof(FaceState), snapshot->component, component_state_size());
    return 0;
}

int face_deserialize(const unsigned char* bytes, size_t size, const char* magic, Snapshot* snapshot, char* why,
                     size_t why_size)
{
    SerialHeader header;
    if (size < sizeof header) {
        snprintf(why, why_size, "%zu bytes is too short", size);
        return -1;
    }
    memcpy(&header, bytes, sizeof header);
    if (memcmp(header.magic, magic, 8) != 0 || header.format != SERIAL_FORMAT) {
        snprintf(why, why_size, "not a state serialised by %s", MODEL_IDENTIFIER);
        return -1;
    }
    if (strncmp(header.guid, MODEL_GUID, sizeof header.guid) != 0 || header.payload_size != snapshot_bytes()
        || size != face_serialized_size()) {
        snprintf(why, why_size, "state of another build (GUID %.40s, %zu bytes)", header.guid, size);
        return -1;
    }
    memcpy(&snapshot->face, bytes + sizeof header, sizeof(FaceState));
    memcpy(snapshot->component, bytes + sizeof header + sizeof(FaceState), component_state_size());
    return 0;
}
