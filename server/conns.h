/* The daemon's own accounting of its HTTP connections: a limit per client
 * address and in total that is answered (503) instead of a silent close, and
 * deadlines for a request's headers and body that a periodic sweep enforces by
 * shutting the socket down (libmicrohttpd itself only knows an idle timeout,
 * which a client sending one byte now and then never reaches). */
#ifndef GRD_CONNS_H
#define GRD_CONNS_H

#include <sys/socket.h>

typedef struct GrdConn GrdConn;

enum GrdConnPhase { GRD_CONN_HEADERS = 0, GRD_CONN_BODY = 1, GRD_CONN_RESPONDING = 2 };
enum GrdConnRefusal { GRD_CONN_OK = 0, GRD_CONN_PER_ADDRESS = 1, GRD_CONN_TOTAL = 2 };

/* Limits and deadlines (seconds); starts the sweep thread. 0 on success. */
int grd_conns_start(double header_s, double body_s, int per_address, int total);
void grd_conns_stop(void);

/* A new connection (socket fd, peer address): NULL only when out of memory.
 * Whether a limit refuses it is decided here, once. */
GrdConn *grd_conn_open(int fd, const struct sockaddr *peer);
void grd_conn_close(GrdConn *c);
/* The request on c entered a phase; its deadline counts from now. */
void grd_conn_phase(GrdConn *c, enum GrdConnPhase phase);
/* The limit that refused c (GRD_CONN_OK when none). */
enum GrdConnRefusal grd_conn_refused(const GrdConn *c);

#endif
