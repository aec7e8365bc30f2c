/* Build-time generator: prints modelDescription.xml from the model's variable
 * declaration (the same table the FMU binary is compiled from). Fails the build
 * on an unknown unit or an unresolvable dependency. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "variables.h"
#include "units.h"

typedef struct { const char *name; int kg, m, s, A, K, mol, cd, rad; double factor, offset; } Unit;
typedef struct { const char *unit, *name; double factor, offset; } DisplayUnit;

/* the units of the layer and of the model (units.h, the model's MODEL_UNITS) */
#define UNIT_(name, kg, m, s, A, K, mol, cd, rad, factor, offset) \
    { name, kg, m, s, A, K, mol, cd, rad, factor, offset },
#define DISPLAY_(unit, name, factor, offset) { unit, name, factor, offset },
#define SKIP_(...)
static const Unit units[] = { FMU_ALL_UNITS(UNIT_, SKIP_) };
static const DisplayUnit display_units[] = { FMU_ALL_UNITS(SKIP_, DISPLAY_) { NULL, NULL, 0.0, 0.0 } };
#define NUNITS (sizeof units / sizeof units[0])

static void die(const char *what, const char *name)
{
    fprintf(stderr, "gen_md: %s: %s\n", what, name);
    exit(1);
}

static const Unit *find_unit(const char *name)
{
    for (size_t i = 0; i < NUNITS; i++)
        if (strcmp(units[i].name, name) == 0) return &units[i];
    die("unit declared neither in the layer (units.h) nor in the model's MODEL_UNITS", name);
    return NULL;
}

/* declarations are consistent: unique unit names, display units of declared units, unique per unit */
static void check_units(void)
{
    for (size_t i = 0; i < NUNITS; i++)
        for (size_t j = i + 1; j < NUNITS; j++)
            if (strcmp(units[i].name, units[j].name) == 0) die("unit declared twice", units[i].name);
    for (const DisplayUnit *d = display_units; d->unit; d++) {
        find_unit(d->unit);
        if (!(d->factor != 0.0)) die("display unit with factor 0", d->name);
        for (const DisplayUnit *e = d + 1; e->unit; e++)
            if (strcmp(d->unit, e->unit) == 0 && strcmp(d->name, e->name) == 0)
                die("display unit declared twice", d->name);
    }
}

static void xml_text(const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<': fputs("&lt;", stdout); break;
        case '>': fputs("&gt;", stdout); break;
        case '&': fputs("&amp;", stdout); break;
        case '"': fputs("&quot;", stdout); break;
        default: putchar(*s);
        }
    }
}

static int index_of(const char *name, size_t len)
{
    for (int i = 0; i < FMU_NVARS; i++)
        if (strlen(fmu_variables[i].name) == len && strncmp(fmu_variables[i].name, name, len) == 0) return i + 1;
    char buf[256];
    snprintf(buf, sizeof buf, "%.*s", (int)len, name);
    die("dependency names no variable", buf);
    return 0;
}

static void unknown(int vr, const char *deps)
{
    printf("      <Unknown index=\"%d\"", vr + 1);
    if (deps) {
        printf(" dependencies=\"");
        const char *p = deps;
        int first = 1;
        while (*p) {
            while (*p == ' ') p++;
            size_t len = strcspn(p, " ");
            if (len == 0) break;
            printf(first ? "%d" : " %d", index_of(p, len));
            first = 0;
            p += len;
        }
        printf("\"");
    }
    printf("/>\n");
}

static const char *causality[] = { "parameter", "input", "output", "local" };

/* shortest decimal that reads back as the same double */
static void shortest(char *buf, size_t n, double x)
{
    for (int digits = 6; digits <= 17; digits++) {
        snprintf(buf, n, "%.*g", digits, x);
        if (strtod(buf, NULL) == x) return;
    }
}

static void number_attr(const char *attr, double x)
{
    char buf[40];
    if (fabs(x) >= FMU_INF) return;
    shortest(buf, sizeof buf, x);
    printf(" %s=\"%s\"", attr, buf);
}

/* <SourceFiles> of the source FMU (FMI 2.0 section 2.2, "sources"): the C files in sources/ that
 * an importer compiles into one binary (headers are found in sources/ itself). Given as the arguments
 * of gen_md by the build, which knows the model's sources; printed as file names only. */
static void source_files(int n, char **paths)
{
    if (n == 0) return;
    printf("    <SourceFiles>\n");
    for (int i = 0; i < n; i++) {
        const char *base = strrchr(paths[i], '/');
        printf("      <File name=\"");
        xml_text(base ? base + 1 : paths[i]);
        printf("\"/>\n");
    }
    printf("    </SourceFiles>\n");
}

int main(int argc, char **argv)
{
    int nsources = argc - 1;
    char **sources = argv + 1;
    char guid[FMU_GUID_LEN];
    fmu_guid(guid);

    printf("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    printf("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"%s\" guid=\"%s\"\n", MODEL_IDENTIFIER, guid);
    printf("  description=\"");
    xml_text(MODEL_DESCRIPTION);
    printf("\"\n  generationTool=\"glue-dosing fmu-src/fmi/gen_md\" version=\"%s\"\n", FMU_VERSION);
    printf("  variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n");
    printf("  <ModelExchange modelIdentifier=\"%s\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\"\n"
           "    providesDirectionalDerivative=\"false\" completedIntegratorStepNotNeeded=\"true\">\n",
           MODEL_IDENTIFIER);
    source_files(nsources, sources);
    printf("  </ModelExchange>\n");
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\"\n"
           "    canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canGetAndSetFMUstate=\"true\"\n"
           "    canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\">\n",
           MODEL_IDENTIFIER);
    source_files(nsources, sources);
    printf("  </CoSimulation>\n");

    /* units actually used, in declaration order, with their display units */
    check_units();
    printf("  <UnitDefinitions>\n");
    for (size_t u = 0; u < NUNITS; u++) {
        int used = 0;
        for (int i = 0; i < FMU_NVARS; i++)
            if (fmu_variables[i].unit && find_unit(fmu_variables[i].unit) == &units[u]) used = 1;
        if (!used) continue;
        const Unit *x = &units[u];
        printf("    <Unit name=\"");
        xml_text(x->name);
        printf("\">\n      <BaseUnit");
        const struct { const char *attr; int exponent; } base[] = {
            { "kg", x->kg }, { "m", x->m }, { "s", x->s }, { "A", x->A }, { "K", x->K }, { "mol", x->mol },
            { "cd", x->cd }, { "rad", x->rad } };
        for (size_t k = 0; k < sizeof base / sizeof base[0]; k++)
            if (base[k].exponent) printf(" %s=\"%d\"", base[k].attr, base[k].exponent);
        if (x->factor != 1.0) number_attr("factor", x->factor);
        if (x->offset != 0.0) number_attr("offset", x->offset);
        printf("/>\n");
        for (const DisplayUnit *d = display_units; d->unit; d++) {
            if (strcmp(d->unit, x->name) != 0) continue;
            printf("      <DisplayUnit name=\"");
            xml_text(d->name);
            printf("\"");
            if (d->factor != 1.0) number_attr("factor", d->factor);
            if (d->offset != 0.0) number_attr("offset", d->offset);
            printf("/>\n");
        }
        printf("    </Unit>\n");
    }
    printf("  </UnitDefinitions>\n");

    printf("  <LogCategories>\n"
           "    <Category name=\"logEvents\" description=\"Instantiation, initialization and mode changes\"/>\n"
           "    <Category name=\"logStatusWarning\" description=\"Warnings\"/>\n"
           "    <Category name=\"logStatusDiscard\" description=\"Discarded calls\"/>\n"
           "    <Category name=\"logStatusError\" description=\"Errors (always logged)\"/>\n"
           "    <Category name=\"logStatusFatal\" description=\"Fatal errors\"/>\n"
           "    <Category name=\"logNonFinite\" description=\"Errors of a step or evaluation whose result was "
           "not finite (the model diverged; always logged)\"/>\n"
           "    <Category name=\"logAll\" description=\"Everything\"/>\n"
           "  </LogCategories>\n");
    char stop[40], step[40];
    shortest(stop, sizeof stop, MODEL_STOP_TIME);
    shortest(step, sizeof step, MODEL_STEP_SIZE);
    printf("  <DefaultExperiment startTime=\"0\" stopTime=\"%s\" stepSize=\"%s\"/>\n", stop, step);

    printf("  <ModelVariables>\n");
    for (int i = 0; i < FMU_NVARS; i++) {
        const FmuVariable *v = &fmu_variables[i];
        printf("    <!-- %d -->\n    <ScalarVariable name=\"", i + 1);
        xml_text(v->name);
        printf("\" valueReference=\"%d\" causality=\"%s\" variability=\"%s\"", i, causality[v->causality],
               v->variability == FMU_FIXED ? "fixed" : "continuous");
        if (v->causality == FMU_LOCAL || v->causality == FMU_OUTPUT)
            printf(" initial=\"%s\"", v->initial == FMU_EXACT ? "exact" : "calculated");
        printf("\n      description=\"");
        xml_text(v->description);
        printf("\">\n      ");
        int has_start = v->initial == FMU_EXACT;
        switch (v->type) {
        case FMU_REAL:
            printf("<Real unit=\"");
            xml_text(v->unit);
            printf("\"");
            if (has_start) number_attr("start", v->start);
            number_attr("min", v->min);
            number_attr("max", v->max);
            if (v->derivative_of >= 0) printf(" derivative=\"%d\"", v->derivative_of + 1);
            printf("/>\n");
            break;
        case FMU_INTEGER:
            printf("<Integer start=\"%d\" min=\"%d\" max=\"%d\"/>\n", (int)v->start, (int)v->min, (int)v->max);
            break;
        case FMU_BOOLEAN:
            printf("<Boolean start=\"%s\"/>\n", v->start != 0.0 ? "true" : "false");
            break;
        }
        printf("    </ScalarVariable>\n");
    }
    printf("  </ModelVariables>\n");

    printf("  <ModelStructure>\n    <Outputs>\n");
    for (int i = 0; i < FMU_NVARS; i++)
        if (fmu_variables[i].causality == FMU_OUTPUT) unknown(i, fmu_variables[i].deps);
    printf("    </Outputs>\n");
    if (FMU_NX > 0) {
        printf("    <Derivatives>\n");
        for (int k = 0; k < FMU_NX; k++) unknown(fmu_states[k].derivative, fmu_variables[fmu_states[k].derivative].deps);
        printf("    </Derivatives>\n");
    }
    printf("    <InitialUnknowns>\n");
    for (int i = 0; i < FMU_NVARS; i++)
        if (fmu_variables[i].initial == FMU_CALCULATED &&
            (fmu_variables[i].causality == FMU_OUTPUT || fmu_variables[i].derivative_of >= 0))
            unknown(i, NULL);
    printf("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    return 0;
}
