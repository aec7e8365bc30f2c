/* Core: logging through the front's adapter of the importer's logger, with the standard categories. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include "fmu.h"

static const struct { const char *name; unsigned bit; } categories[] = {
    { "logEvents", FMU_LOG_EVENTS },         { "logStatusWarning", FMU_LOG_WARNING },
    { "logStatusDiscard", FMU_LOG_DISCARD }, { "logStatusError", FMU_LOG_ERROR },
    { "logStatusFatal", FMU_LOG_FATAL },     { "logNonFinite", FMU_LOG_NON_FINITE },
    { "logAll", FMU_LOG_ALL },
};

int fmu_log_category(const char *name)
{
    for (size_t i = 0; name && i < sizeof categories / sizeof categories[0]; i++)
        if (strcmp(name, categories[i].name) == 0) return (int)categories[i].bit;
    return 0;
}

static const char *category_name(unsigned bit)
{
    for (size_t i = 0; i < sizeof categories / sizeof categories[0]; i++)
        if (categories[i].bit == bit) return categories[i].name;
    return "logAll";
}

static void vlog(const FmuInstance *c, FmuStatus status, unsigned category, const char *fmt, va_list ap)
{
    if (!c || !c->cb.log || !c->cb.logger) return;
    bool problem = status != FMU_STATUS_OK;
    if (!problem && !(c->logging_on && (c->categories & category))) return;
    char msg[1024];
    vsnprintf(msg, sizeof msg, fmt, ap);
    for (char *p = msg; *p; p++) if (*p == '%') *p = '#';   /* an FMI 2.0 logger treats msg as a format */
    c->cb.log(c, status, category_name(category), msg);
}

void fmu_log(const FmuInstance *c, FmuStatus status, unsigned category, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, category, fmt, ap);
    va_end(ap);
}

static FmuStatus verror(FmuInstance *c, unsigned category, const char *fmt, va_list ap)
{
    vlog(c, FMU_STATUS_ERROR, category, fmt, ap);
    if (c && c->d.mode != FMU_FATAL) c->d.mode = FMU_ERROR;
    return FMU_STATUS_ERROR;
}

FmuStatus fmu_error(FmuInstance *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    FmuStatus st = verror(c, FMU_LOG_ERROR, fmt, ap);
    va_end(ap);
    return st;
}

FmuStatus fmu_error_as(FmuInstance *c, unsigned category, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    FmuStatus st = verror(c, category, fmt, ap);
    va_end(ap);
    return st;
}

void *fmu_calloc(const FmuInstance *c, size_t n, size_t size) { return c->cb.allocateMemory(n, size); }
void fmu_free(const FmuInstance *c, void *p) { if (p) c->cb.freeMemory(p); }
