/* ride_bag._rcltake: take every serialized message waiting on an rcl subscription in one call.
 *
 * Why compiled: rclpy's take (Subscription.handle.take_message) costs several microseconds per
 * message in Python (a guard, the pybind11 call, an info dict), which was most of what the
 * recorder spent per message. Here one call takes up to `limit` messages with
 * rcl_take_serialized_message and returns them as three lists (CDR bytes, receive times,
 * source times). It also sees what rclpy's take leaves out, the publisher of each message
 * (rmw_message_info_t.publisher_gid), so it counts the messages missing from each publisher's
 * sequence numbers ("gaps"): lost in transport or overwritten in a full KEEP_LAST queue, which
 * DDS does not report.
 *
 * librcl is not linked: the function is looked up in the librcl.so that rclpy has already
 * loaded (dlopen RTLD_NOLOAD), so the module builds with the headers alone and always calls the
 * same library as rclpy. The caller holds the subscription's handle (`with sub.handle:`) while
 * calling take(). ride_bag.bag_recorder_node falls back to rclpy's take if this module is missing.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <rcl/publisher.h>
#include <rcl/subscription.h>
#include <rcl/types.h>
#include <rcl/wait.h>
#include <rmw/types.h>

typedef rcl_ret_t (*take_serialized_fn)(const rcl_subscription_t *, rcl_serialized_message_t *,
                                        rmw_message_info_t *, rmw_subscription_allocation_t *);
typedef rcl_ret_t (*publish_serialized_fn)(const rcl_publisher_t *, const rcl_serialized_message_t *,
                                           rmw_publisher_allocation_t *);
typedef void (*reset_error_fn)(void);
typedef rcl_wait_set_t (*zero_wait_set_fn)(void);
typedef rcl_ret_t (*wait_set_init_fn)(rcl_wait_set_t *, size_t, size_t, size_t, size_t, size_t, size_t,
                                      rcl_context_t *, rcl_allocator_t);
typedef rcl_ret_t (*wait_set_fini_fn)(rcl_wait_set_t *);
typedef rcl_ret_t (*wait_set_clear_fn)(rcl_wait_set_t *);
typedef rcl_ret_t (*wait_set_add_subscription_fn)(rcl_wait_set_t *, const rcl_subscription_t *, size_t *);
typedef rcl_ret_t (*wait_set_add_guard_fn)(rcl_wait_set_t *, const rcl_guard_condition_t *, size_t *);
typedef rcl_ret_t (*wait_fn)(rcl_wait_set_t *, int64_t);

static take_serialized_fn take_serialized = NULL;
static publish_serialized_fn publish_serialized_impl = NULL;
static zero_wait_set_fn zero_wait_set = NULL;
static wait_set_init_fn wait_set_init = NULL;
static wait_set_fini_fn wait_set_fini = NULL;
static wait_set_clear_fn wait_set_clear = NULL;
static wait_set_add_subscription_fn wait_set_add_subscription = NULL;
static wait_set_add_guard_fn wait_set_add_guard = NULL;
static wait_fn wait_impl = NULL;
static reset_error_fn reset_error = NULL;

static void *alloc_fn(size_t size, void *state) { (void)state; return malloc(size); }
static void dealloc_fn(void *p, void *state) { (void)state; free(p); }
static void *realloc_fn(void *p, size_t size, void *state) { (void)state; return realloc(p, size); }
static void *zalloc_fn(size_t n, size_t size, void *state) { (void)state; return calloc(n, size); }

typedef struct {
  uint8_t gid[RMW_GID_STORAGE_SIZE];
  uint64_t last;
} Publisher;

typedef struct {
  PyObject_HEAD
  const rcl_subscription_t *subscription;
  rcl_serialized_message_t message;
  Publisher *publishers;
  Py_ssize_t n_publishers;
  Py_ssize_t capacity;
  Py_ssize_t last_hit;
  unsigned long long gaps;
  int sequence_numbers;          /* 0: the rmw gives none, so gaps are not counted */
} Taker;

static int Taker_init(Taker *self, PyObject *args, PyObject *kwds)
{
  unsigned long long pointer;
  static char *kwlist[] = {"subscription_pointer", NULL};
  if (!PyArg_ParseTupleAndKeywords(args, kwds, "K", kwlist, &pointer)) {
    return -1;
  }
  if (pointer == 0) {
    PyErr_SetString(PyExc_ValueError, "null subscription pointer");
    return -1;
  }
  self->subscription = (const rcl_subscription_t *)(uintptr_t)pointer;
  memset(&self->message, 0, sizeof(self->message));
  self->message.allocator.allocate = alloc_fn;
  self->message.allocator.deallocate = dealloc_fn;
  self->message.allocator.reallocate = realloc_fn;
  self->message.allocator.zero_allocate = zalloc_fn;
  self->message.allocator.state = NULL;
  self->message.buffer_capacity = 1024;
  self->message.buffer = malloc(self->message.buffer_capacity);
  if (self->message.buffer == NULL) {
    PyErr_NoMemory();
    return -1;
  }
  self->publishers = NULL;
  self->n_publishers = self->capacity = self->last_hit = 0;
  self->gaps = 0;
  self->sequence_numbers = 1;
  return 0;
}

static void Taker_dealloc(Taker *self)
{
  free(self->message.buffer);
  free(self->publishers);
  Py_TYPE(self)->tp_free((PyObject *)self);
}

/* count the messages skipped in this message's publisher's sequence numbers */
static int count_gap(Taker *self, const rmw_message_info_t *info)
{
  uint64_t seq = info->publication_sequence_number;
  if (seq == RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED) {
    self->sequence_numbers = 0;
    return 0;
  }
  Publisher *p = NULL;
  if (self->last_hit < self->n_publishers &&
    memcmp(self->publishers[self->last_hit].gid, info->publisher_gid.data, RMW_GID_STORAGE_SIZE) == 0)
  {
    p = &self->publishers[self->last_hit];
  } else {
    for (Py_ssize_t i = 0; i < self->n_publishers; i++) {
      if (memcmp(self->publishers[i].gid, info->publisher_gid.data, RMW_GID_STORAGE_SIZE) == 0) {
        p = &self->publishers[i];
        self->last_hit = i;
        break;
      }
    }
  }
  if (p == NULL) {                 /* a publisher's first message here: nothing before it counts */
    if (self->n_publishers == self->capacity) {
      Py_ssize_t capacity = self->capacity ? 2 * self->capacity : 4;
      Publisher *grown = realloc(self->publishers, (size_t)capacity * sizeof(Publisher));
      if (grown == NULL) {
        PyErr_NoMemory();
        return -1;
      }
      self->publishers = grown;
      self->capacity = capacity;
    }
    p = &self->publishers[self->n_publishers];
    memcpy(p->gid, info->publisher_gid.data, RMW_GID_STORAGE_SIZE);
    p->last = seq;
    self->last_hit = self->n_publishers++;
    return 0;
  }
  if (seq > p->last) {
    self->gaps += seq - p->last - 1;
    p->last = seq;
  }
  return 0;
}

/* take one message into self->message: 1 taken, 0 none waiting, -1 an error (raised) */
static int take_one(Taker *self, rmw_message_info_t *info)
{
  memset(info, 0, sizeof(*info));
  rcl_ret_t ret = take_serialized(self->subscription, &self->message, info, NULL);
  if (ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED) {
    return 0;
  }
  if (ret != RCL_RET_OK) {
    if (reset_error != NULL) {
      reset_error();
    }
    PyErr_Format(PyExc_RuntimeError, "rcl_take_serialized_message failed (rcl_ret_t %d)", (int)ret);
    return -1;
  }
  return 1;
}

static PyObject *Taker_take(Taker *self, PyObject *args)
{
  Py_ssize_t limit;
  if (!PyArg_ParseTuple(args, "n", &limit)) {
    return NULL;
  }
  PyObject *datas = PyList_New(0), *received = PyList_New(0), *source = PyList_New(0);
  if (datas == NULL || received == NULL || source == NULL) {
    goto fail;
  }
  for (Py_ssize_t i = 0; i < limit; i++) {
    rmw_message_info_t info;
    int taken = take_one(self, &info);
    if (taken < 0) {
      goto fail;
    }
    if (taken == 0) {
      break;
    }
    PyObject *data = PyBytes_FromStringAndSize((const char *)self->message.buffer,
        (Py_ssize_t)self->message.buffer_length);
    PyObject *t_recv = PyLong_FromLongLong(info.received_timestamp);
    PyObject *t_src = PyLong_FromLongLong(info.source_timestamp);
    int bad = data == NULL || t_recv == NULL || t_src == NULL ||
      PyList_Append(datas, data) || PyList_Append(received, t_recv) || PyList_Append(source, t_src);
    Py_XDECREF(data);
    Py_XDECREF(t_recv);
    Py_XDECREF(t_src);
    if (bad || count_gap(self, &info)) {
      goto fail;
    }
  }
  return Py_BuildValue("(NNN)", datas, received, source);
fail:
  Py_XDECREF(datas);
  Py_XDECREF(received);
  Py_XDECREF(source);
  return NULL;
}

/* the CDR time stamp (sec, nanosec) at `offset` (4: after the encapsulation header; 8: in the
 * first element of a leading sequence, whose length must be > 0), in ns; -1 if none (not plain
 * CDR, too short, negative): the rules of ride_bag.bag_recording.cdr_stamp_ns */
static int64_t cdr_stamp(const uint8_t *data, size_t n, Py_ssize_t offset)
{
  if (n < (size_t)offset + 8 || data[0] != 0 || data[1] > 1) {
    return -1;
  }
  int little = data[1] == 1;
  uint32_t words[2];
  for (int w = 0; w < 2; w++) {
    const uint8_t *b = data + offset + 4 * w;
    words[w] = little ? (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24
                      : (uint32_t)b[3] | (uint32_t)b[2] << 8 | (uint32_t)b[1] << 16 | (uint32_t)b[0] << 24;
  }
  if (offset == 8) {
    const uint8_t *b = data + 4;
    uint32_t length = little ? (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24
                             : (uint32_t)b[3] | (uint32_t)b[2] << 8 | (uint32_t)b[1] << 16 | (uint32_t)b[0] << 24;
    if (length == 0) {
      return -1;
    }
  }
  int32_t sec = (int32_t)words[0];
  if (sec < 0 || words[1] >= 1000000000u) {
    return -1;
  }
  return (int64_t)sec * 1000000000 + words[1];
}

static int append_u64(PyObject *list, unsigned long long v)
{
  PyObject *o = PyLong_FromUnsignedLongLong(v);
  if (o == NULL) {
    return -1;
  }
  int r = PyList_Append(list, o);
  Py_DECREF(o);
  return r;
}

/* take_records(limit, channel_id, records, log_times, offsets, stamp_offset, fallback_ns):
 * take up to `limit` messages and append each as an MCAP Message record to the bytearray
 * `records` (its log time and offset to the lists: the chunk's message index), as
 * ride_bag.mcapwrite.McapWriter.add_message does. Log time: the receive time (stamp_offset < 0)
 * or the CDR stamp at stamp_offset, else fallback_ns. Publish time: the source time (0: the
 * log time). Returns (messages, the last one's CDR bytes or None, largest log time or -1). */
static PyObject *Taker_take_records(Taker *self, PyObject *args)
{
  Py_ssize_t limit, stamp_offset;
  unsigned int channel_id;
  long long fallback;
  PyObject *records, *logs, *offsets;
  if (!PyArg_ParseTuple(args, "nIO!O!O!nL", &limit, &channel_id, &PyByteArray_Type, &records,
    &PyList_Type, &logs, &PyList_Type, &offsets, &stamp_offset, &fallback))
  {
    return NULL;
  }
  Py_ssize_t count = 0;
  long long latest = -1;
  const uint8_t *last = NULL;
  size_t last_length = 0;
  Py_ssize_t last_at = 0;
  for (; count < limit; count++) {
    rmw_message_info_t info;
    int taken = take_one(self, &info);
    if (taken < 0) {
      return NULL;
    }
    if (taken == 0) {
      break;
    }
    const uint8_t *data = self->message.buffer;
    size_t n = self->message.buffer_length;
    long long log_time = info.received_timestamp;
    if (stamp_offset >= 0) {
      int64_t stamp = cdr_stamp(data, n, stamp_offset);
      log_time = stamp >= 0 ? stamp : fallback;
    }
    long long publish_time = info.source_timestamp ? info.source_timestamp : log_time;
    Py_ssize_t at = PyByteArray_GET_SIZE(records);
    if (PyByteArray_Resize(records, at + 31 + (Py_ssize_t)n) < 0) {
      return NULL;
    }
    uint8_t *out = (uint8_t *)PyByteArray_AS_STRING(records) + at;
    uint64_t fields[4] = {22 + (uint64_t)n, 0, (uint64_t)log_time, (uint64_t)publish_time};
    out[0] = 0x05;                                   /* Message: opcode, record length, */
    memcpy(out + 1, &fields[0], 8);                  /* channel id, sequence 0, log time, */
    uint16_t cid = (uint16_t)channel_id;             /* publish time (little endian hosts) */
    memcpy(out + 9, &cid, 2);
    uint32_t sequence = 0;
    memcpy(out + 11, &sequence, 4);
    memcpy(out + 15, &fields[2], 8);
    memcpy(out + 23, &fields[3], 8);
    memcpy(out + 31, data, n);
    if (append_u64(logs, (unsigned long long)log_time) || append_u64(offsets, (unsigned long long)at) ||
      count_gap(self, &info))
    {
      return NULL;
    }
    if (log_time > latest) {
      latest = log_time;
    }
    last = out + 31;
    last_length = n;
    last_at = at + 31;
  }
  PyObject *last_data;
  if (last == NULL) {
    last_data = Py_None;
    Py_INCREF(Py_None);
  } else {
    last_data = PyBytes_FromStringAndSize(PyByteArray_AS_STRING(records) + last_at, (Py_ssize_t)last_length);
    if (last_data == NULL) {
      return NULL;
    }
  }
  return Py_BuildValue("(nNL)", count, last_data, latest);
}

static PyObject *Taker_get_gaps(Taker *self, void *closure)
{
  (void)closure;
  if (!self->sequence_numbers) {
    Py_RETURN_NONE;
  }
  return PyLong_FromUnsignedLongLong(self->gaps);
}

static PyObject *Taker_get_publishers(Taker *self, void *closure)
{
  (void)closure;
  return PyLong_FromSsize_t(self->n_publishers);
}

static PyMethodDef Taker_methods[] = {
  {"take", (PyCFunction)Taker_take, METH_VARARGS,
    "take(limit) -> (datas, received_ns, source_ns): up to limit messages waiting on the "
    "subscription, as CDR bytes with their receive and source times"},
  {"take_records", (PyCFunction)Taker_take_records, METH_VARARGS,
    "take_records(limit, channel_id, records, log_times, offsets, stamp_offset, fallback_ns) -> "
    "(n, last CDR bytes or None, largest log time or -1): messages appended as MCAP Message "
    "records to a chunk's bytearray and its message index lists"},
  {NULL, NULL, 0, NULL}
};

static PyGetSetDef Taker_getset[] = {
  {"gaps", (getter)Taker_get_gaps, NULL,
    "messages missing from the publishers' sequence numbers since each one's first message "
    "taken here (None if the rmw gives no sequence numbers)", NULL},
  {"publishers", (getter)Taker_get_publishers, NULL, "publishers seen", NULL},
  {NULL, NULL, NULL, NULL, NULL}
};

static PyTypeObject TakerType = {
  PyVarObject_HEAD_INIT(NULL, 0)
  .tp_name = "ride_bag._rcltake.Taker",
  .tp_doc = "Taker(subscription_pointer): takes serialized messages from an rcl subscription "
    "(rclpy's Subscription.handle.pointer) and counts publisher sequence gaps",
  .tp_basicsize = sizeof(Taker),
  .tp_flags = Py_TPFLAGS_DEFAULT,
  .tp_new = PyType_GenericNew,
  .tp_init = (initproc)Taker_init,
  .tp_dealloc = (destructor)Taker_dealloc,
  .tp_methods = Taker_methods,
  .tp_getset = Taker_getset,
};

/* Waiter(context_pointer, guard_condition_pointer): an rcl wait set of its own over the recording
 * subscriptions and one guard condition (to wake it), waited on with the GIL released: the
 * recorder's take thread waits here instead of in rclpy's executor, whose round trip (a wait set
 * rebuilt in Python from every entity of the node) cost far more per wake-up than taking the
 * messages. The subscriptions must be waited on by nothing else (rmw_fastrtps attaches one wait
 * set at a time to a subscription). */
typedef struct {
  PyObject_HEAD
  rcl_context_t *context;
  const rcl_guard_condition_t *guard;
  rcl_wait_set_t wait_set;
  int initialized;
  const rcl_subscription_t **subscriptions;
  Py_ssize_t n;
} Waiter;

static rcl_allocator_t own_allocator(void)
{
  rcl_allocator_t a;
  a.allocate = alloc_fn;
  a.deallocate = dealloc_fn;
  a.reallocate = realloc_fn;
  a.zero_allocate = zalloc_fn;
  a.state = NULL;
  return a;
}

static void Waiter_release(Waiter *self)
{
  if (self->initialized) {
    if (wait_set_fini(&self->wait_set) != RCL_RET_OK && reset_error != NULL) {
      reset_error();
    }
    self->initialized = 0;
  }
  free(self->subscriptions);
  self->subscriptions = NULL;
  self->n = 0;
}

static int Waiter_init(Waiter *self, PyObject *args, PyObject *kwds)
{
  unsigned long long context, guard;
  static char *kwlist[] = {"context_pointer", "guard_condition_pointer", NULL};
  if (!PyArg_ParseTupleAndKeywords(args, kwds, "KK", kwlist, &context, &guard)) {
    return -1;
  }
  if (wait_impl == NULL) {
    PyErr_SetString(PyExc_RuntimeError, "rcl wait set functions not found in librcl");
    return -1;
  }
  self->context = (rcl_context_t *)(uintptr_t)context;
  self->guard = (const rcl_guard_condition_t *)(uintptr_t)guard;
  self->wait_set = zero_wait_set();
  self->initialized = 0;
  self->subscriptions = NULL;
  self->n = 0;
  return 0;
}

static void Waiter_dealloc(Waiter *self)
{
  Waiter_release(self);
  Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *rcl_failure(const char *what, rcl_ret_t ret)
{
  if (reset_error != NULL) {
    reset_error();
  }
  PyErr_Format(PyExc_RuntimeError, "%s failed (rcl_ret_t %d)", what, (int)ret);
  return NULL;
}

/* set_subscriptions(pointers): the subscriptions to wait on (the wait set is rebuilt) */
static PyObject *Waiter_set_subscriptions(Waiter *self, PyObject *args)
{
  PyObject *pointers;
  if (!PyArg_ParseTuple(args, "O!", &PyList_Type, &pointers)) {
    return NULL;
  }
  Py_ssize_t n = PyList_GET_SIZE(pointers);
  const rcl_subscription_t **subs = calloc((size_t)(n > 0 ? n : 1), sizeof(*subs));
  if (subs == NULL) {
    return PyErr_NoMemory();
  }
  for (Py_ssize_t i = 0; i < n; i++) {
    unsigned long long p = PyLong_AsUnsignedLongLong(PyList_GET_ITEM(pointers, i));
    if (PyErr_Occurred()) {
      free(subs);
      return NULL;
    }
    subs[i] = (const rcl_subscription_t *)(uintptr_t)p;
  }
  Waiter_release(self);
  rcl_ret_t ret = wait_set_init(&self->wait_set, (size_t)n, 1, 0, 0, 0, 0, self->context, own_allocator());
  if (ret != RCL_RET_OK) {
    free(subs);
    self->wait_set = zero_wait_set();
    return rcl_failure("rcl_wait_set_init", ret);
  }
  self->initialized = 1;
  self->subscriptions = subs;
  self->n = n;
  Py_RETURN_NONE;
}

/* wait(timeout_ns) -> indices of the subscriptions with messages waiting (empty: the timeout or
 * the guard condition); the GIL is released while waiting */
static PyObject *Waiter_wait(Waiter *self, PyObject *args)
{
  long long timeout;
  if (!PyArg_ParseTuple(args, "L", &timeout)) {
    return NULL;
  }
  if (!self->initialized) {
    PyErr_SetString(PyExc_RuntimeError, "Waiter.wait before set_subscriptions");
    return NULL;
  }
  rcl_ret_t ret = wait_set_clear(&self->wait_set);
  if (ret != RCL_RET_OK) {
    return rcl_failure("rcl_wait_set_clear", ret);
  }
  for (Py_ssize_t i = 0; i < self->n; i++) {
    ret = wait_set_add_subscription(&self->wait_set, self->subscriptions[i], NULL);
    if (ret != RCL_RET_OK) {
      return rcl_failure("rcl_wait_set_add_subscription", ret);
    }
  }
  ret = wait_set_add_guard(&self->wait_set, self->guard, NULL);
  if (ret != RCL_RET_OK) {
    return rcl_failure("rcl_wait_set_add_guard_condition", ret);
  }
  Py_BEGIN_ALLOW_THREADS
  ret = wait_impl(&self->wait_set, (int64_t)timeout);
  Py_END_ALLOW_THREADS
  PyObject *ready = PyList_New(0);
  if (ready == NULL) {
    return NULL;
  }
  if (ret == RCL_RET_TIMEOUT) {
    if (reset_error != NULL) {
      reset_error();
    }
    return ready;
  }
  if (ret != RCL_RET_OK) {
    Py_DECREF(ready);
    return rcl_failure("rcl_wait", ret);
  }
  for (Py_ssize_t i = 0; i < self->n && (size_t)i < self->wait_set.size_of_subscriptions; i++) {
    if (self->wait_set.subscriptions[i] != NULL) {
      PyObject *index = PyLong_FromSsize_t(i);
      if (index == NULL || PyList_Append(ready, index) < 0) {
        Py_XDECREF(index);
        Py_DECREF(ready);
        return NULL;
      }
      Py_DECREF(index);
    }
  }
  return ready;
}

static PyObject *Waiter_close(Waiter *self, PyObject *unused)
{
  (void)unused;
  Waiter_release(self);
  Py_RETURN_NONE;
}

static PyMethodDef Waiter_methods[] = {
  {"set_subscriptions", (PyCFunction)Waiter_set_subscriptions, METH_VARARGS,
    "set_subscriptions(pointers): the rcl subscriptions (rclpy handle pointers) to wait on"},
  {"wait", (PyCFunction)Waiter_wait, METH_VARARGS,
    "wait(timeout_ns) -> indices of the ready subscriptions (GIL released while waiting)"},
  {"close", (PyCFunction)Waiter_close, METH_NOARGS, "finalize the wait set"},
  {NULL, NULL, 0, NULL}
};

static PyTypeObject WaiterType = {
  PyVarObject_HEAD_INIT(NULL, 0)
  .tp_name = "ride_bag._rcltake.Waiter",
  .tp_doc = "Waiter(context_pointer, guard_condition_pointer): an rcl wait set over subscriptions "
    "and one guard condition, waited on without the GIL",
  .tp_basicsize = sizeof(Waiter),
  .tp_flags = Py_TPFLAGS_DEFAULT,
  .tp_new = PyType_GenericNew,
  .tp_init = (initproc)Waiter_init,
  .tp_dealloc = (destructor)Waiter_dealloc,
  .tp_methods = Waiter_methods,
};

/* publish_serialized(publisher_pointer, datas): publish CDR byte strings in one call (the
 * benchmark's producer: a load that a Python loop of rclpy publishes could not make) */
static PyObject *publish_serialized(PyObject *self, PyObject *args)
{
  (void)self;
  unsigned long long pointer;
  PyObject *datas;
  if (!PyArg_ParseTuple(args, "KO!", &pointer, &PyList_Type, &datas)) {
    return NULL;
  }
  if (pointer == 0 || publish_serialized_impl == NULL) {
    PyErr_SetString(PyExc_ValueError, "null publisher pointer or rcl_publish_serialized_message missing");
    return NULL;
  }
  Py_ssize_t n = PyList_GET_SIZE(datas);
  rcl_serialized_message_t *messages = calloc((size_t)(n > 0 ? n : 1), sizeof(rcl_serialized_message_t));
  if (messages == NULL) {
    return PyErr_NoMemory();
  }
  for (Py_ssize_t i = 0; i < n; i++) {
    PyObject *item = PyList_GET_ITEM(datas, i);
    if (!PyBytes_Check(item)) {
      free(messages);
      PyErr_SetString(PyExc_TypeError, "publish_serialized: every item must be bytes");
      return NULL;
    }
    messages[i].buffer = (uint8_t *)PyBytes_AS_STRING(item);
    messages[i].buffer_length = messages[i].buffer_capacity = (size_t)PyBytes_GET_SIZE(item);
    messages[i].allocator.allocate = alloc_fn;
    messages[i].allocator.deallocate = dealloc_fn;
    messages[i].allocator.reallocate = realloc_fn;
    messages[i].allocator.zero_allocate = zalloc_fn;
  }
  const rcl_publisher_t *publisher = (const rcl_publisher_t *)(uintptr_t)pointer;
  rcl_ret_t ret = RCL_RET_OK;
  Py_ssize_t done = 0;
  Py_BEGIN_ALLOW_THREADS
  for (; done < n; done++) {
    ret = publish_serialized_impl(publisher, &messages[done], NULL);
    if (ret != RCL_RET_OK) {
      break;
    }
  }
  Py_END_ALLOW_THREADS
  free(messages);
  if (ret != RCL_RET_OK) {
    if (reset_error != NULL) {
      reset_error();
    }
    PyErr_Format(PyExc_RuntimeError, "rcl_publish_serialized_message failed (rcl_ret_t %d) after %zd",
      (int)ret, done);
    return NULL;
  }
  return PyLong_FromSsize_t(done);
}

static PyMethodDef module_methods[] = {
  {"publish_serialized", publish_serialized, METH_VARARGS,
    "publish_serialized(publisher_pointer, datas) -> n: publish a list of CDR byte strings with "
    "rcl_publish_serialized_message (rclpy's Publisher.handle.pointer; hold the handle)"},
  {NULL, NULL, 0, NULL}
};

static struct PyModuleDef module = {
  PyModuleDef_HEAD_INIT, "_rcltake",
  "Compiled take loop over rcl_take_serialized_message (see ride_bag.bag_recorder_node).", -1,
  module_methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__rcltake(void)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
  PyErr_SetString(PyExc_ImportError, "ride_bag._rcltake writes MCAP records for little-endian hosts only");
  return NULL;
#endif
  void *rcl = dlopen("librcl.so", RTLD_LAZY | RTLD_NOLOAD);
  if (rcl != NULL) {
    take_serialized = (take_serialized_fn)dlsym(rcl, "rcl_take_serialized_message");
  }
  if (take_serialized == NULL) {
    take_serialized = (take_serialized_fn)dlsym(RTLD_DEFAULT, "rcl_take_serialized_message");
  }
  void *lib = rcl != NULL ? rcl : RTLD_DEFAULT;
  publish_serialized_impl = (publish_serialized_fn)dlsym(lib, "rcl_publish_serialized_message");
  zero_wait_set = (zero_wait_set_fn)dlsym(lib, "rcl_get_zero_initialized_wait_set");
  wait_set_init = (wait_set_init_fn)dlsym(lib, "rcl_wait_set_init");
  wait_set_fini = (wait_set_fini_fn)dlsym(lib, "rcl_wait_set_fini");
  wait_set_clear = (wait_set_clear_fn)dlsym(lib, "rcl_wait_set_clear");
  wait_set_add_subscription = (wait_set_add_subscription_fn)dlsym(lib, "rcl_wait_set_add_subscription");
  wait_set_add_guard = (wait_set_add_guard_fn)dlsym(lib, "rcl_wait_set_add_guard_condition");
  wait_impl = (wait_fn)dlsym(lib, "rcl_wait");
  if (!zero_wait_set || !wait_set_init || !wait_set_fini || !wait_set_clear || !wait_set_add_subscription ||
    !wait_set_add_guard)
  {
    wait_impl = NULL;                /* Waiter() then refuses; Taker works without it */
  }
  if (take_serialized == NULL) {
    PyErr_SetString(PyExc_ImportError,
      "rcl_take_serialized_message not found: import rclpy before ride_bag._rcltake");
    return NULL;
  }
  void *rcutils = dlopen("librcutils.so", RTLD_LAZY | RTLD_NOLOAD);
  if (rcutils != NULL) {
    reset_error = (reset_error_fn)dlsym(rcutils, "rcutils_reset_error");
  }
  if (PyType_Ready(&TakerType) < 0 || PyType_Ready(&WaiterType) < 0) {
    return NULL;
  }
  PyObject *m = PyModule_Create(&module);
  if (m == NULL) {
    return NULL;
  }
  Py_INCREF(&TakerType);
  if (PyModule_AddObject(m, "Taker", (PyObject *)&TakerType) < 0) {
    Py_DECREF(&TakerType);
    Py_DECREF(m);
    return NULL;
  }
  Py_INCREF(&WaiterType);
  if (PyModule_AddObject(m, "Waiter", (PyObject *)&WaiterType) < 0) {
    Py_DECREF(&WaiterType);
    Py_DECREF(m);
    return NULL;
  }
  return m;
}
