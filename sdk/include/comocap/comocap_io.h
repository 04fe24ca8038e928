/**
 * @file comocap_io.h
 * Measurement sources (a live UDP stream, a recording file, records pushed by the
 * engine), ordering, statistics, and crash-safe recording. The wire format is in
 * docs/wire-format.md; the design in docs/io.md.
 *
 * Threads. A source has two sides:
 *  - the producer side: a UDP source's own network thread, and comocap_source_push_datagram /
 *    comocap_source_push_ranges, which may be called from any thread, concurrently with each other
 *    and with the engine side (they take a short internal lock per datagram and never wait for
 *    the engine: when the queue is full the newest datagram is dropped and counted);
 *  - the engine side: comocap_source_drain / comocap_source_finish, which feed the attached
 *    tracker; call them from the thread that owns the tracker, never concurrently with another
 *    call on that tracker or on the source's recorder.
 * comocap_source_get_sender_stats, comocap_source_get_totals and comocap_source_wait are also safe
 * from any thread. Every other call on a source follows comocap.h's rule (no overlapping calls).
 *
 * Ordering. Records are applied in timestamp order: a record is held until the newest timestamp
 * seen is reorder_window seconds past it. Records that arrive after a later-stamped record has been
 * applied are late; datagrams whose (sender, sequence) was already seen are duplicates; records from
 * senders not in the list are unknown. All three are counted and dropped, never applied twice.
 */
#ifndef COMOCAP_IO_H_
#define COMOCAP_IO_H_

#include "comocap/comocap.h"

#ifdef __cplusplus
extern "C" {
#endif


/** The wire/recording format version this library reads and writes. */
#define COMOCAP_WIRE_FORMAT_VERSION 1u
/** The sender id a recording's chunks carry. */
#define COMOCAP_RECORDER_SENDER 0xFFFFFFFEu

/** A measurement source: a UDP stream, a recording file, or records pushed by the caller. */
typedef struct comocap_source_T* comocap_source;
/** An append-only recording file of measurements. */
typedef struct comocap_recorder_T* comocap_recorder;

/** How a source hands its records to the attached tracker. */
typedef enum comocap_apply_mode {
  /** Per timestamp: that timestamp's records in a fixed order, then comocap_tracker_advance to it.
   *  Estimates depend only on the records, not on how they arrived: replay is bit-identical. */
  COMOCAP_APPLY_STEPPED = 0,
  /** Records are queued on the tracker as soon as ordering releases them; the engine advances the
   *  tracker itself (lowest latency; estimates then depend on when the engine advanced). */
  COMOCAP_APPLY_PUSH = 1,
  COMOCAP_APPLY_MAX_ENUM = 0x7FFFFFFF
} comocap_apply_mode;

/** Options of a measurement source (comocap_source_create). */
typedef struct comocap_source_config {
  comocap_structure_type type; /**< COMOCAP_TYPE_SOURCE_CONFIG */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  double reorder_window;       /**< s of timestamp time a record may wait for earlier ones, [0, 60] */
  uint32_t queue_capacity;     /**< records between producer and engine, >= 1636 (one full datagram) */
  uint32_t reorder_capacity;   /**< records held for ordering; when full the oldest is applied early */
  comocap_apply_mode apply_mode; /**< how records reach the attached tracker */
  comocap_bool32 realtime;     /**< file sources: release records at the pace of their timestamps */
  const uint32_t* senders;     /**< known sender ids (copied); NULL/0 = any, up to 1024 distinct */
  uint32_t sender_count;       /**< number of ids in senders */
} comocap_source_config;
/** Initialises a comocap_source_config: its type tag, next = NULL and the defaults. */
#define COMOCAP_SOURCE_CONFIG_INIT \
  {COMOCAP_TYPE_SOURCE_CONFIG, NULL, 0.0, 65536u, 65536u, COMOCAP_APPLY_STEPPED, 0, NULL, 0u}

/** Per-sender counters. Datagram counts: malformed, crc_failures. Record counts: the others. */
typedef struct comocap_sender_stats {
  comocap_structure_type type; /**< COMOCAP_TYPE_SENDER_STATS */
  void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  uint32_t sender;             /**< the sender id of the datagrams */
  uint64_t received;           /**< records in well-formed datagrams */
  uint64_t applied;            /**< records the tracker accepted */
  uint64_t late;               /**< dropped: older than the reorder window allows */
  uint64_t duplicate;          /**< dropped: their (sender, sequence) was seen before */
  uint64_t malformed;          /**< datagrams refused by the decoder (any reason, CRC included) */
  uint64_t crc_failures;       /**< of those, CRC-32 mismatches */
  uint64_t queue_overflows;    /**< dropped: the queue was full */
  uint64_t invalid;            /**< refused by the tracker (unknown transceiver, range out of domain...) */
} comocap_sender_stats;
/** Initialises a comocap_sender_stats: its type tag, next = NULL and the defaults. */
#define COMOCAP_SENDER_STATS_INIT {COMOCAP_TYPE_SENDER_STATS, NULL, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u}

/** Counters of a source over every sender (comocap_source_get_totals). */
typedef struct comocap_source_totals {
  comocap_structure_type type; /**< COMOCAP_TYPE_SOURCE_TOTALS */
  void* next;                  /**< extension chain: NULL (no extension is defined yet) */
  comocap_sender_stats all;    /**< sums over every sender, plus malformed datagrams of no known sender */
  uint64_t datagrams;          /**< datagrams offered, valid or not */
  uint64_t unknown_sender;     /**< records from senders not in the list (dropped) */
  uint64_t reorder_overflows;  /**< records applied early because the reorder buffer was full */
  uint64_t queued;             /**< records waiting in the queue now */
  uint64_t held;               /**< records held for ordering now */
  uint64_t file_skipped_bytes; /**< file sources: bytes of torn or corrupt chunks skipped */
  uint64_t file_chunks;        /**< file sources: measurement chunks recovered */
} comocap_source_totals;
/** Initialises a comocap_source_totals: its type tag, next = NULL and the defaults. */
#define COMOCAP_SOURCE_TOTALS_INIT \
  {COMOCAP_TYPE_SOURCE_TOTALS, NULL, COMOCAP_SENDER_STATS_INIT, 0u, 0u, 0u, 0u, 0u, 0u, 0u}

/** Opens a source. url: "udp://HOST:PORT" (IPv4, "[IPv6]", or a host name; port 0 = any free
 *  port, see comocap_source_get_local_port) starts a network thread bound to that address;
 *  "file://PATH" reads a recording (its torn tail or corrupt chunks are skipped and counted);
 *  "push:" makes a source fed only by the push calls. config may be NULL for the defaults.
 *  Errors: ADDRESS, NETWORK, FILE_IO, FORMAT_MAGIC, FORMAT_VERSION, PARSE, TRUNCATED,
 *  CONFIG_INVALID, STRUCTURE_TYPE, DUPLICATE_ID (a sender listed twice). Details of a failed
 *  create: comocap_thread_last_error(). Any thread. */
COMOCAP_API comocap_result comocap_source_create(const char* url, const comocap_source_config* config,
                                                 comocap_source* out_source);
/** Stops the network thread (within about 20 ms) and frees the source; NULL or any invalid handle
 *  is a no-op. Records still queued or held are discarded (call comocap_source_finish first to
 *  apply them). */
COMOCAP_API void comocap_source_destroy(comocap_source source);
/** The details of the last failed call on this source, or "". Valid until the next call on it. */
COMOCAP_API const char* comocap_source_last_error(comocap_source source);
/** The UDP port a udp:// source is bound to (0 for other sources). */
COMOCAP_API comocap_result comocap_source_get_local_port(comocap_source source, uint16_t* out_port);

/** Attaches the tracker the engine side feeds (NULL detaches). The source does not own it: detach
 *  or destroy the source before destroying the tracker. */
COMOCAP_API comocap_result comocap_source_attach(comocap_source source, comocap_tracker tracker);
/** Engine side: takes up to max_records (0 = all) queued records, orders them and applies what the
 *  window releases to the attached tracker (and the recorder, if set). *out_applied (may be NULL)
 *  receives how many the tracker accepted. Returns COMOCAP_END_OF_STREAM once a file source is
 *  wholly applied. Errors: CALL_ORDER (no tracker attached). Never blocks on the network. */
COMOCAP_API comocap_result comocap_source_drain(comocap_source source, uint32_t max_records,
                                                uint32_t* out_applied);
/** Engine side, end of a stream: drains and applies everything held for ordering. */
COMOCAP_API comocap_result comocap_source_finish(comocap_source source, uint32_t* out_applied);
/** Waits up to timeout_s for queued records (for an engine-side feeder thread). *out_ready (may be
 *  NULL) is COMOCAP_TRUE when records are queued. Any thread. */
COMOCAP_API comocap_result comocap_source_wait(comocap_source source, double timeout_s, comocap_bool32* out_ready);

/** Producer side, any thread: decodes one datagram in the wire format and queues its records.
 *  Errors (counted as malformed, nothing queued): TRUNCATED, PARSE (oversized, inconsistent),
 *  FORMAT_MAGIC, FORMAT_VERSION, CHECKSUM. A duplicate or unknown sender is SUCCESS (counted). */
COMOCAP_API comocap_result comocap_source_push_datagram(comocap_source source, const void* data, size_t size);
/** Producer side, any thread: queues records already decoded, as datagram (sender, sequence).
 *  Errors: STRUCTURE_TYPE, NOT_FINITE, INVALID_ARGUMENT, UNKNOWN_ID (sender not in the list),
 *  QUEUE_FULL (dropped, counted). A duplicate (sender, sequence) is SUCCESS and counted. */
COMOCAP_API comocap_result comocap_source_push_ranges(comocap_source source, uint32_t sender,
                                                      uint32_t sequence,
                                                      const comocap_range_measurement* ranges,
                                                      uint32_t count);

/** Per-sender statistics, two-call idiom; each element's type must be COMOCAP_TYPE_SENDER_STATS.
 *  Counters are read one by one (each exact, not one consistent snapshot). Any thread. */
COMOCAP_API comocap_result comocap_source_get_sender_stats(comocap_source source, uint32_t capacity,
                                                           uint32_t* out_count,
                                                           comocap_sender_stats* out_stats);
/** Totals. Any thread. */
COMOCAP_API comocap_result comocap_source_get_totals(comocap_source source, comocap_source_totals* out_totals);
/** File sources: fills an empty rig with the recording's rig. NOT_READY for other sources;
 *  CALL_ORDER when the rig is not empty. */
COMOCAP_API comocap_result comocap_source_get_rig(comocap_source source, comocap_rig rig);

/** Options of a recorder (comocap_recorder_create). */
typedef struct comocap_recorder_config {
  comocap_structure_type type; /**< COMOCAP_TYPE_RECORDER_CONFIG */
  const void* next;            /**< extension chain: NULL (no extension is defined yet) */
  double flush_period;         /**< s between chunk writes; a crash loses at most this much, [0, 3600] */
  uint32_t max_chunk_records;  /**< a chunk is written when it holds this many records */
  comocap_bool32 sync;         /**< fdatasync after each chunk (survives power loss; slower) */
} comocap_recorder_config;
/** Initialises a comocap_recorder_config: its type tag, next = NULL and the defaults. */
#define COMOCAP_RECORDER_CONFIG_INIT {COMOCAP_TYPE_RECORDER_CONFIG, NULL, 0.1, 8192u, 0}

/** Creates (truncates) a recording file and writes the rig into it. config may be NULL.
 *  Errors: FILE_IO, CONFIG_INVALID, STRUCTURE_TYPE, HANDLE_INVALID; the details in
 *  comocap_thread_last_error(). Any thread. */
COMOCAP_API comocap_result comocap_recorder_create(const char* path, comocap_rig rig,
                                                   const comocap_recorder_config* config,
                                                   comocap_recorder* out_recorder);
/** Writes what is pending, closes the file and frees the recorder; NULL or any invalid handle is
 *  a no-op. Detach it from any source first. */
COMOCAP_API void comocap_recorder_destroy(comocap_recorder recorder);
/** The details of the last failed call on this recorder, or "". Valid until the next call on it. */
COMOCAP_API const char* comocap_recorder_last_error(comocap_recorder recorder);
/** Appends records (e.g. ones the engine feeds the tracker itself). Errors: STRUCTURE_TYPE,
 *  NOT_FINITE, FILE_IO. */
COMOCAP_API comocap_result comocap_recorder_write_ranges(comocap_recorder recorder,
                                                         const comocap_range_measurement* ranges,
                                                         uint32_t count);
/** Writes the pending chunk now. */
COMOCAP_API comocap_result comocap_recorder_flush(comocap_recorder recorder);
/** Chunks and records written to the file so far (either pointer may be NULL). */
COMOCAP_API comocap_result comocap_recorder_get_counts(comocap_recorder recorder, uint64_t* out_chunks,
                                                       uint64_t* out_records);
/** Every record the source applies is also written to the recorder (NULL stops that). The
 *  recorder is used from the engine side: do not call it concurrently with drain. */
COMOCAP_API comocap_result comocap_source_set_recorder(comocap_source source, comocap_recorder recorder);

/** Encodes records as one datagram (sender, sequence) into buffer. *out_size receives the size;
 *  with a too-small capacity it is set and SIZE_INSUFFICIENT returned. At most 1636 records.
 *  Errors (the details in comocap_thread_last_error()): INVALID_ARGUMENT, STRUCTURE_TYPE,
 *  NOT_FINITE. Any thread. */
COMOCAP_API comocap_result comocap_encode_ranges(uint32_t sender, uint32_t sequence,
                                                 const comocap_range_measurement* ranges, uint32_t count,
                                                 void* buffer, size_t capacity, size_t* out_size);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COMOCAP_IO_H_ */
