/* Connection accounting and request deadlines (see conns.h).
 *
 * libmicrohttpd reports every connection's start and end (its notify-connection
 * callback), and the HTTP layer reports each request's phase: waiting for the
 * request line and headers (from the connection's start or the previous
 * response), reading the body (from the first call of the request handler),
 * responding (no deadline of ours; the idle timeout covers a slow reader). The
 * sweep thread looks at every connection a few times a second; one past its
 * phase's deadline gets a 408 when nothing else can be on the wire (the
 * connection's first request, or its body phase), then its socket is shut
 * down, which libmicrohttpd sees as the peer's end and closes as usual.
 *
 * The socket is only touched under the table's lock, and libmicrohttpd reports
 * a connection's end (grd_conn_close, which takes the lock) before it closes
 * the socket, so the sweep never shuts down a descriptor reused by another. */
#include "conns.h"

#include <netinet/in.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "util.h"

struct GrdConn {
    GrdConn *prev, *next;
    int fd;
    int family;
    unsigned char addr[16];
    double t0; /* start of the current phase */
    enum GrdConnPhase phase;
    long requests; /* completed requests */
    enum GrdConnRefusal refused;
    int expired;
};

static pthread_mutex_t lock_ = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t wake_ = PTHREAD_COND_INITIALIZER;
static GrdConn *head_ = NULL;
static long count_ = 0;
static double header_s_ = 15, body_s_ = 120;
static int per_address_ = 64, total_ = 1000;
static int running_ = 0;
static pthread_t sweeper_;

static int same_address(const GrdConn *a, int family, const unsigned char *addr)
{
    size_t n = family == AF_INET6 ? 16 : 4;
    return a->family == family && memcmp(a->addr, addr, n) == 0;
}

GrdConn *grd_conn_open(int fd, const struct sockaddr *peer)
{
    GrdConn *c = calloc(1, sizeof *c);
    if (!c) {
        return NULL;
    }
    c->fd = fd;
    c->family = peer ? peer->sa_family : AF_UNSPEC;
    if (c->family == AF_INET) {
        memcpy(c->addr, &((const struct sockaddr_in *)peer)->sin_addr, 4);
    } else if (c->family == AF_INET6) {
        memcpy(c->addr, &((const struct sockaddr_in6 *)peer)->sin6_addr, 16);
    }
    c->t0 = grd_now_s();
    c->phase = GRD_CONN_HEADERS;
    pthread_mutex_lock(&lock_);
    long same = 0;
    for (const GrdConn *o = head_; o; o = o->next) {
        same += !o->expired && same_address(o, c->family, c->addr);
    }
    if (count_ >= total_) {
        c->refused = GRD_CONN_TOTAL;
    } else if (same >= per_address_) {
        c->refused = GRD_CONN_PER_ADDRESS;
    }
    c->next = head_;
    if (head_) {
        head_->prev = c;
    }
    head_ = c;
    count_++;
    pthread_mutex_unlock(&lock_);
    return c;
}

void grd_conn_close(GrdConn *c)
{
    if (!c) {
        return;
    }
    pthread_mutex_lock(&lock_);
    if (c->prev) {
        c->prev->next = c->next;
    } else {
        head_ = c->next;
    }
    if (c->next) {
        c->next->prev = c->prev;
    }
    count_--;
    pthread_mutex_unlock(&lock_);
    free(c);
}

void grd_conn_phase(GrdConn *c, enum GrdConnPhase phase)
{
    if (!c) {
        return;
    }
    pthread_mutex_lock(&lock_);
    if (phase == GRD_CONN_HEADERS && c->phase != GRD_CONN_HEADERS) {
        c->requests++;
    }
    c->phase = phase;
    c->t0 = grd_now_s();
    pthread_mutex_unlock(&lock_);
}

enum GrdConnRefusal grd_conn_refused(const GrdConn *c)
{
    return c ? c->refused : GRD_CONN_OK;
}

/* Best effort: the socket is about to be shut down either way. */
static void send_408(int fd, int body_phase)
{
    char body[320], msg[640];
    int bl = snprintf(body, sizeof body,
                      "{\"type\":\"https://granary.dev/problems/request-timeout\","
                      "\"title\":\"Request Timeout\",\"status\":408,\"detail\":\"the request's "
                      "%s did not arrive within %g s\"}",
                      body_phase ? "body" : "headers", body_phase ? body_s_ : header_s_);
    int n = snprintf(msg, sizeof msg,
                     "HTTP/1.1 408 Request Timeout\r\nConnection: close\r\n"
                     "Content-Type: application/problem+json\r\nContent-Length: %d\r\n\r\n%s",
                     bl, body);
    if (n > 0 && (size_t)n < sizeof msg) {
        ssize_t w = send(fd, msg, (size_t)n, MSG_DONTWAIT | MSG_NOSIGNAL);
        (void)w;
    }
}

static void *sweep(void *arg)
{
    (void)arg;
    pthread_mutex_lock(&lock_);
    while (running_) {
        double now = grd_now_s();
        for (GrdConn *c = head_; c; c = c->next) {
            double limit = c->phase == GRD_CONN_HEADERS ? header_s_ : body_s_;
            if (c->expired || c->phase == GRD_CONN_RESPONDING || now - c->t0 <= limit) {
                continue;
            }
            c->expired = 1;
            if (c->phase == GRD_CONN_BODY || c->requests == 0) {
                send_408(c->fd, c->phase == GRD_CONN_BODY);
            }
            shutdown(c->fd, SHUT_RDWR);
        }
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 200 * 1000 * 1000;
        if (ts.tv_nsec >= 1000 * 1000 * 1000) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000 * 1000 * 1000;
        }
        pthread_cond_timedwait(&wake_, &lock_, &ts);
    }
    pthread_mutex_unlock(&lock_);
    return NULL;
}

int grd_conns_start(double header_s, double body_s, int per_address, int total)
{
    pthread_mutex_lock(&lock_);
    header_s_ = header_s;
    body_s_ = body_s;
    per_address_ = per_address;
    total_ = total;
    running_ = 1;
    pthread_mutex_unlock(&lock_);
    if (pthread_create(&sweeper_, NULL, sweep, NULL) != 0) {
        running_ = 0;
        return -1;
    }
    return 0;
}

void grd_conns_stop(void)
{
    pthread_mutex_lock(&lock_);
    int was = running_;
    running_ = 0;
    pthread_cond_signal(&wake_);
    pthread_mutex_unlock(&lock_);
    if (was) {
        pthread_join(sweeper_, NULL);
    }
}
