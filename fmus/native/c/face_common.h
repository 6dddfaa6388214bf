/* What the FMI 2.0 and FMI 3.0 faces (fmi2_face.c; fmi3_face.c, fmi3_state.c) share: the
 * face's own state beside the component's, feedthrough outputs evaluated when read, and
 * FMU state snapshots with their serialised form.  Functions here log nothing: they
 * return 0, or -1 with the reason in why, and each face reports it in its FMI version's
 * terms. */
#ifndef ROTORDROP_FACE_COMMON_H
#define ROTORDROP_FACE_COMMON_H

#include <stddef.h>

#include "component.h"

#define MESSAGE_SIZE 256
#define REASON_SIZE 160   /* a component's reason, quoted inside a MESSAGE_SIZE message */

/* everything that a saved FMU state holds besides the component's own struct */
typedef struct {
    double values[N_VARIABLES];
    double time;                 /* s, the end of the last step */
    int built;                   /* the physics was built at the end of initialisation */
    int failed;
    char failure[MESSAGE_SIZE];
} FaceState;

typedef struct {
    FaceState face;
    ComponentState* component;   /* component_state_size() bytes */
} Snapshot;

/* the state of a fresh instance: start values, nothing built */
void face_reset(FaceState* face, ComponentState* component);
/* every parameter with a physical range (model_ports.h: PORT_MIN, PORT_MAX, from
 * fmus/parameter_ranges.py) inside it; 0, or -1 naming the first outside, with its range */
int face_check_ranges(const double* values, char* why, size_t why_size);
/* a feedthrough output vr for the inputs as set now (before initialisation ends, from a
 * provisional build of the parameters set so far) */
int face_live_value(const FaceState* face, const ComponentState* component, unsigned vr, double* value,
                    char* why, size_t why_size);

Snapshot* face_snapshot_new(void);
void face_snapshot_free(Snapshot* snapshot);
void face_snapshot_take(Snapshot* snapshot, const FaceState* face, const ComponentState* component);
void face_snapshot_put(const Snapshot* snapshot, FaceState* face, ComponentState* component);

/* Serialised form: a header (magic, format, payload size, the build's GUID), then
 * FaceState and the component's struct as bytes of this platform (little-endian IEEE
 * doubles on x86_64 Linux and Windows).  The magic (8 bytes) names the FMI version's
 * face; the GUID ties the bytes to the build that wrote them. */
size_t face_serialized_size(void);
int face_serialize(const Snapshot* snapshot, const char* magic, unsigned char* bytes, size_t size, char* why,
                   size_t why_size);
int face_deserialize(const unsigned char* bytes, size_t size, const char* magic, Snapshot* snapshot, char* why,
                     size_t why_size);

#endif
